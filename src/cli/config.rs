//! `homview config`: the full default settings file, each field with its documentation.

use std::process::ExitCode;

pub fn run() -> anyhow::Result<ExitCode> {
    print!("{}", homview::Config::documented_defaults());
    Ok(ExitCode::SUCCESS)
}
