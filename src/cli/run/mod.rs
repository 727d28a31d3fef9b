//! `lanetrack run`, in two layers as ripgrep does it: [`args`] parses the flags, [`plan`] checks
//! and combines them into one [`plan::Plan`] before anything is opened (its scale-out part in
//! [`scale`]); [`single`] and [`batch`] run the plan (one input, or several), both through
//! [`job::run_one`], a batch's files each by way of [`turn`] (skip, download, upload).
//!
//! ```text
//! args ─▶ scale ─▶ plan ─┬─▶ single ─────────┐
//!                        └─▶ batch ─▶ turn ──┴─▶ job (one input through lanetrack::Pipeline)
//! ```

mod args;
mod batch;
mod clash;
mod job;
mod markers;
mod plan;
mod scale;
mod signals;
mod single;
mod turn;

use std::process::ExitCode;

pub use args::RunArgs;

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let plan = plan::Plan::new(args)?;
    match &plan.work {
        plan::Work::Single(job) => single::run(&plan.settings, job),
        plan::Work::Batch(b) => batch::run(&plan.settings, b),
    }
}
