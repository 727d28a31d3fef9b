//! Sets `cfg(shared_data)` when `../shared/data` (real footage kept beside the repository, not
//! in it) is there, so that the tests which need it are marked ignored, with the reason, when it
//! is not: the test output then counts and lists them as skipped instead of passing them
//! silently.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(shared_data)");
    // The folder's parent: it changes when `shared/` appears or goes.
    println!("cargo::rerun-if-changed=..");
    println!("cargo::rerun-if-changed=../shared/data");
    if std::path::Path::new("../shared/data").is_dir() {
        println!("cargo::rustc-cfg=shared_data");
    }
}
