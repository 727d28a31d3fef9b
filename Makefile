# Convenience wrappers; scripts/dev.sh does the work (and installs what is missing).
.PHONY: run test bench setup
run:
	bash scripts/dev.sh run
test:
	bash scripts/dev.sh test
bench:
	bash scripts/dev.sh bench
setup:
	bash scripts/dev.sh setup
