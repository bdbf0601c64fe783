//! Which share of a dataset this machine tracks: `--shard I/N`, or the index of the array job
//! it runs in (Slurm job arrays, Kubernetes Indexed Jobs; docs/cluster.md).

use anyhow::Context;

/// Parses `--shard I/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected I/N such as 0/4, got {s:?}"))?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("bad shard index in {s:?}"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("bad shard count in {s:?}"))?,
    );
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 <= I < N"));
    }
    Ok((i, n))
}

/// The shard from the environment of an array job, if any. Slurm ranges with a step
/// (`--array=0-8:2`) are supported; a list (`--array=1,3,7`) is not evenly spaced and is an
/// error asking for `--shard`.
pub fn shard_from_env() -> anyhow::Result<Option<(usize, usize)>> {
    let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    let num = |k: &str, v: String| -> anyhow::Result<usize> {
        v.trim()
            .parse()
            .with_context(|| format!("{k}={v:?} is not a whole number"))
    };
    if let (Some(id), Some(count)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT")) {
        let opt = |k: &str| var(k).map(|v| num(k, v)).transpose();
        let min = opt("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = opt("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
        let max = opt("SLURM_ARRAY_TASK_MAX")?;
        let (id, count) = (
            num("SLURM_ARRAY_TASK_ID", id)?,
            num("SLURM_ARRAY_TASK_COUNT", count)?,
        );
        anyhow::ensure!(
            step > 0 && count > 0,
            "SLURM array with step {step} and {count} tasks"
        );
        if let Some(max) = max {
            anyhow::ensure!(
                max == min + (count - 1) * step,
                "SLURM array {min}..{max} with {count} tasks is not evenly spaced by its step \
                 {step} (a list such as --array=1,3,7?): give each task --shard I/{count} yourself"
            );
        }
        let offset = id
            .checked_sub(min)
            .filter(|o| o % step == 0 && o / step < count);
        let offset = offset.with_context(|| {
            format!("SLURM array task {id} is not one of {min}, {min}+{step}, ... ({count} tasks)")
        })?;
        return Ok(Some((offset / step, count)));
    }
    if let Some(idx) = var("JOB_COMPLETION_INDEX") {
        let count = var("HOMVIEW_SHARD_COUNT").context(
            "JOB_COMPLETION_INDEX is set: set HOMVIEW_SHARD_COUNT to the job's completions",
        )?;
        let (i, n) = (
            num("JOB_COMPLETION_INDEX", idx)?,
            num("HOMVIEW_SHARD_COUNT", count)?,
        );
        anyhow::ensure!(n > 0 && i < n, "JOB_COMPLETION_INDEX {i} outside 0..{n}");
        return Ok(Some((i, n)));
    }
    if let Some(n) = var("HOMVIEW_SHARD_COUNT") {
        eprintln!(
            "homview: warning: HOMVIEW_SHARD_COUNT={n} is set but no JOB_COMPLETION_INDEX (nor a \
             Slurm array): tracking every sequence, not a shard"
        );
    }
    Ok(None)
}
