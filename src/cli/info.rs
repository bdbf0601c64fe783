//! `homview info`: the adapter in use and its limits.

use std::process::ExitCode;

use anyhow::bail;
use homview::gpu::{Backend, Compute};

use super::ComputeChoice;

pub fn run(choice: &ComputeChoice) -> anyhow::Result<ExitCode> {
    let compute = if choice.backend == Backend::Auto {
        // Describe the adapter there is even when auto passes it over.
        println!("{}", Compute::explain_auto(choice.adapter.as_deref()));
        match Compute::open(Backend::Gpu, choice.adapter.as_deref()) {
            Ok(c) => c,
            Err(_) => Compute::Cpu,
        }
    } else {
        choice.open()?
    };
    match compute {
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
