#![allow(dead_code)]
pub mod live;

use std::path::{Path, PathBuf};

use homview::gpu::GpuContext;

/// A fresh, empty folder `homview-<suite>-<name>-<random>` under the temporary directory,
/// removed with everything in it when the guard drops (when the test ends, passed or failed:
/// a panic unwinds through it), whatever the test's children left there.
pub fn tmpdir(suite: &str, name: &str) -> TestDir {
    TestDir(
        tempfile::Builder::new()
            .prefix(&format!("homview-{suite}-{name}-"))
            .tempdir()
            .unwrap(),
    )
}

/// A test's folder (see [`tmpdir`]): a path while it lives, removed when it drops.
pub struct TestDir(tempfile::TempDir);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<std::ffi::OsStr> for TestDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.path().as_os_str()
    }
}

/// Writes `s` to `p`, making its folder first; returns `p`.
pub fn write(p: &Path, s: &str) -> PathBuf {
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(p, s).unwrap();
    p.to_path_buf()
}

/// Runs `homview --backend cpu ARGS`, failing the test with its stderr unless it succeeds;
/// returns what it printed.
pub fn homview_ok(args: &[&str]) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Runs `ffmpeg -v error -y -nostdin ARGS`, failing the test unless it succeeds.
pub fn ffmpeg(args: &[&str]) {
    let st = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-nostdin"])
        .args(args)
        .status()
        .expect("ffmpeg runs (scripts/test.sh installs it)");
    assert!(st.success(), "ffmpeg {args:?} failed");
}

/// The GPU for tests that need one. Under `CI=true` a missing adapter fails the test loudly;
/// elsewhere the test is skipped with a message.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::new(None) {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
                panic!("CI=true but no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// A small deterministic PRNG for test inputs (xorshift64*), with a fixed seed so a failure
/// reproduces; HOMVIEW_TEST_SEED=N runs the same tests on other random inputs. The seed is
/// printed (shown on failure).
pub struct TestRng(pub u64);

impl TestRng {
    pub fn fresh() -> Self {
        let seed = std::env::var("HOMVIEW_TEST_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0x005e_ed0f_40e5_u64);
        eprintln!("test seed (HOMVIEW_TEST_SEED): {seed}");
        Self(seed | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    pub fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}
