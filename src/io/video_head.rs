//! A video's decoder started before its size is known: `ffmpeg` decodes while `ffprobe` reads
//! the file (on a 150-frame 720p H.264 flight the probe took 0.09 s of a 0.99 s run, all of it
//! before the first frame), its first output held in chunks until the frames are wanted, then
//! handed over with the rest of its output ([`HeadStart::take`]).
//!
//! Only [`MAX_LIVE`] head starts run at once: a batch opens every video before tracking any,
//! and the first ones tracked are the ones it helps.

use std::collections::VecDeque;
use std::io::Read;
use std::path::Path;
use std::process::{Child, ChildStdout};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Head starts running at once, at most.
pub const MAX_LIVE: usize = 1;
/// Bytes of one held chunk.
const CHUNK: usize = 1 << 20;
/// Chunks held at most before ffmpeg is made to wait (64 MiB: 17 frames of 720p RGBA).
const HELD: usize = 64;

static LIVE: AtomicUsize = AtomicUsize::new(0);

/// A running ffmpeg whose output is being held.
#[derive(Debug)]
pub struct HeadStart {
    child: Option<Child>,
    messages: Option<JoinHandle<String>>,
    stop: Arc<AtomicBool>,
    chunks: Option<Receiver<Vec<u8>>>,
    reader: Option<JoinHandle<ChildStdout>>,
}

/// ffmpeg's output from its first byte: the held chunks, then the pipe.
pub struct HeldThenPipe {
    held: VecDeque<Vec<u8>>,
    offset: usize,
    pipe: ChildStdout,
}

impl Read for HeldThenPipe {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while let Some(front) = self.held.front() {
            if self.offset < front.len() {
                let n = buf.len().min(front.len() - self.offset);
                buf[..n].copy_from_slice(&front[self.offset..self.offset + n]);
                self.offset += n;
                return Ok(n);
            }
            self.held.pop_front();
            self.offset = 0;
        }
        self.pipe.read(buf)
    }
}

/// Fills `buf` from `r` as far as it goes; the bytes read (fewer only at the end).
fn fill(r: &mut impl Read, buf: &mut [u8]) -> usize {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => break,
        }
    }
    got
}

impl HeadStart {
    /// Starts decoding `path` (the same ffmpeg as [`super::video::decode`]); `None` when
    /// [`MAX_LIVE`] are running or ffmpeg cannot be started (decoding later says why).
    pub fn start(path: &Path) -> Option<Self> {
        if LIVE.fetch_add(1, Ordering::SeqCst) >= MAX_LIVE {
            LIVE.fetch_sub(1, Ordering::SeqCst);
            return None;
        }
        let Ok((mut child, messages)) = super::video::spawn_ffmpeg(path) else {
            LIVE.fetch_sub(1, Ordering::SeqCst);
            return None;
        };
        let Some(mut out) = child.stdout.take() else {
            let _ = child.kill();
            let _ = child.wait();
            LIVE.fetch_sub(1, Ordering::SeqCst);
            return None;
        };
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = sync_channel(HELD);
        let stop_reader = Arc::clone(&stop);
        let reader = std::thread::spawn(move || {
            while !stop_reader.load(Ordering::SeqCst) {
                let mut chunk = vec![0u8; CHUNK];
                let n = fill(&mut out, &mut chunk);
                if n == 0 {
                    break;
                }
                chunk.truncate(n);
                if tx.send(chunk).is_err() || n < CHUNK {
                    break;
                }
            }
            out
        });
        Some(Self {
            child: Some(child),
            messages,
            stop,
            chunks: Some(rx),
            reader: Some(reader),
        })
    }

    /// The running decoder: its process, its output from the first byte, and the thread
    /// collecting its messages.
    pub fn take(mut self) -> Option<(Child, HeldThenPipe, Option<JoinHandle<String>>)> {
        self.stop.store(true, Ordering::SeqCst);
        // Drained until the reader ends (it finishes the chunk it is filling first).
        let mut held = VecDeque::new();
        if let Some(rx) = self.chunks.take() {
            while let Ok(c) = rx.recv() {
                held.push_back(c);
            }
        }
        let pipe = self.reader.take()?.join().ok()?;
        let child = self.child.take()?;
        let out = HeldThenPipe {
            held,
            offset: 0,
            pipe,
        };
        Some((child, out, self.messages.take()))
    }
}

impl Drop for HeadStart {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Not taken (the probe failed, or the sequence was never tracked): ffmpeg stopped, the
        // reader let go (a closed channel or pipe ends it).
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        drop(self.chunks.take());
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        LIVE.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_start_not_taken_stops_its_ffmpeg_and_frees_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let video = dir.path().join("t.mp4");
        let st = std::process::Command::new("ffmpeg")
            .args([
                "-v",
                "error",
                "-y",
                "-f",
                "lavfi",
                "-i",
                "testsrc=size=640x480:rate=10",
            ])
            .args(["-frames:v", "300", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
            .arg(&video)
            .status()
            .expect("ffmpeg is installed (scripts/test.sh installs it)");
        assert!(st.success());
        // 300 frames of 1.2 MB: more than it may hold, so its ffmpeg is left waiting.
        let first = HeadStart::start(&video).expect("a place is free");
        let pid = first.child.as_ref().unwrap().id();
        std::thread::sleep(std::time::Duration::from_millis(300));
        drop(first);
        let gone = !Path::new(&format!("/proc/{pid}")).exists()
            || std::fs::read_to_string(format!("/proc/{pid}/stat"))
                .is_ok_and(|s| s.split_whitespace().nth(2) == Some("Z"));
        assert!(gone, "ffmpeg {pid} still runs");
        // Its place is free again, and a taken one reads the video from its first byte.
        let second = HeadStart::start(&video).expect("the place was freed");
        let (mut child, mut out, _) = second.take().unwrap();
        let mut all = Vec::new();
        out.read_to_end(&mut all).unwrap();
        let _ = child.wait();
        assert_eq!(all.len(), 640 * 480 * 4 * 300);
    }
}
