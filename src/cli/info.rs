//! `homview info`: the adapter in use and its limits.

use std::process::ExitCode;

use anyhow::bail;
use homview::gpu::{Backend, Compute};

use super::ComputeChoice;

pub fn run(choice: &ComputeChoice) -> anyhow::Result<ExitCode> {
    match choice.open()? {
        Compute::Gpu(ctx) => println!("{}", ctx.describe()),
        Compute::Cpu => {
            if choice.backend == Backend::Cpu {
                println!("backend: CPU twins (--backend cpu)");
            } else {
                bail!("no GPU adapter found; HomView runs on the CPU twins (--backend cpu)");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
