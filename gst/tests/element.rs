//! `homviewtrack` in real pipelines: frames from an `appsrc`, detections from a file or from
//! ROI metas, tracks back as rows and metas, compared byte for byte with what
//! `homview track --online` writes for the same frames and detections (the same function,
//! `homview::run::track_online`, run here). Also: a flush, a size change and a bad detections
//! file behave as a pipeline author expects; two pipelines of one process share one engine.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use gst::prelude::*;
use gst_video::VideoRegionOfInterestMeta;

fn init() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        gst::init().unwrap();
        gsthomview::plugin_register_static().unwrap();
    });
}

/// A synthetic sequence (seed `seed`, `frames` frames, 320x180) under `root`.
fn sequence(root: &Path, seed: u64, frames: usize) -> homview::io::Sequence {
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Pan, seed, frames, 320, 180);
    let dir = homview::synth::generate(&cfg, root).unwrap().dir;
    homview::io::Sequence::open(&dir).unwrap()
}

/// The sequence's detections, `det/det.txt`.
fn detections(seq: &homview::io::Sequence) -> Vec<homview::Detection> {
    homview::io::read_detections(seq.det_path.as_ref().unwrap(), None)
        .unwrap()
        .rows
}

/// What `homview --backend cpu track SEQ --online` writes for the sequence.
fn cli_rows(seq: &homview::io::Sequence) -> String {
    cli_rows_with(seq, detections(seq))
}

/// As [`cli_rows`], with these detections.
fn cli_rows_with(seq: &homview::io::Sequence, dets: Vec<homview::Detection>) -> String {
    homview::io::write::mot_results_text(&cli_run(seq, dets).0)
}

/// The online run's rows and per-frame homographies.
fn cli_run(
    seq: &homview::io::Sequence,
    dets: Vec<homview::Detection>,
) -> (Vec<homview::TrackRow>, Vec<homview::geometry::Homography>) {
    cli_run_late(seq, dets, 0)
}

/// As [`cli_run`], each frame decided `latency` frames late (`--online --latency N`).
fn cli_run_late(
    seq: &homview::io::Sequence,
    dets: Vec<homview::Detection>,
    latency: usize,
) -> (Vec<homview::TrackRow>, Vec<homview::geometry::Homography>) {
    cli_run_with(seq, dets, latency, &Default::default())
}

/// As [`cli_run_late`], with these settings (`--config`).
fn cli_run_with(
    seq: &homview::io::Sequence,
    dets: Vec<homview::Detection>,
    latency: usize,
    config: &homview::Config,
) -> (Vec<homview::TrackRow>, Vec<homview::geometry::Homography>) {
    let opts = homview::track::TrackOptions {
        latency,
        ..homview::track::TrackOptions::from_config(config, Some(seq.frame_rate))
    };
    let (rows, summary) = homview::run::track_online(
        &homview::gpu::Compute::Cpu,
        seq,
        dets,
        Vec::new(),
        &opts,
        &mut |_, _| {},
    )
    .unwrap();
    (rows, summary.homographies)
}

/// The frames of a sequence as RGBA buffers, 30 fps timestamps.
fn frames(seq: &homview::io::Sequence) -> Vec<gst::Buffer> {
    init();
    seq.frames
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let f = homview::io::frames::decode_frame(p, i as u32 + 1, None).unwrap();
            let mut b = gst::Buffer::from_mut_slice(f.rgba.into_bytes());
            let d = gst::ClockTime::from_nseconds(1_000_000_000 / 30);
            {
                let b = b.get_mut().unwrap();
                b.set_pts(d * i as u64);
                b.set_duration(d);
            }
            b
        })
        .collect()
}

fn caps(w: u32, h: u32) -> gst::Caps {
    gst_video::VideoCapsBuilder::new()
        .format(gst_video::VideoFormat::Rgba)
        .width(w as i32)
        .height(h as i32)
        .framerate(gst::Fraction::new(30, 1))
        .build()
}

/// What a pipeline run ended with: every element message `homview-tracks`, every warning and
/// the error, if any.
#[derive(Default, Debug)]
struct Ended {
    messages: Vec<gst::Structure>,
    warnings: Vec<String>,
    error: Option<String>,
}

/// How many samples the sink took so far.
type Taken = Arc<Mutex<Vec<gst::Sample>>>;

/// `appsrc ! homviewtrack <props> ! appsink`, `push` feeding the source (and seeing what the
/// sink took so far); the samples the sink took.
fn run(
    props: &[(&str, &str)],
    push: impl FnOnce(&gst_app::AppSrc, &Taken) + Send + 'static,
) -> (Ended, Vec<gst::Sample>) {
    init();
    let pipeline = gst::Pipeline::new();
    let src = gst_app::AppSrc::builder().format(gst::Format::Time).build();
    let track = gst::ElementFactory::make("homviewtrack")
        .name("tracker")
        .build()
        .unwrap();
    track.set_property("backend", "cpu");
    for (k, v) in props {
        track.set_property_from_str(k, v);
    }
    let sink = gst_app::AppSink::builder().sync(false).build();
    let samples: Taken = Arc::new(Mutex::new(Vec::new()));
    let keep = samples.clone();
    let seen = samples.clone();
    sink.set_callbacks(
        gst_app::AppSinkCallbacks::builder()
            .new_sample(move |s| {
                keep.lock()
                    .unwrap()
                    .push(s.pull_sample().map_err(|_| gst::FlowError::Eos)?);
                Ok(gst::FlowSuccess::Ok)
            })
            .build(),
    );
    pipeline
        .add_many([src.upcast_ref(), &track, sink.upcast_ref()])
        .unwrap();
    gst::Element::link_many([src.upcast_ref(), &track, sink.upcast_ref()]).unwrap();
    // A start that fails (bad settings) posts its error on the bus, read below.
    let _ = pipeline.set_state(gst::State::Playing);
    let feeder = std::thread::spawn(move || push(&src, &seen));
    let bus = pipeline.bus().unwrap();
    let mut ended = Ended::default();
    loop {
        let Some(msg) = bus.timed_pop(gst::ClockTime::from_seconds(120)) else {
            ended.error = Some("timed out".into());
            break;
        };
        match msg.view() {
            gst::MessageView::Eos(_) => break,
            gst::MessageView::Error(e) => {
                let from = msg.src().map(|s| s.name().to_string()).unwrap_or_default();
                ended.error = Some(format!(
                    "{from}: {} {}",
                    e.error(),
                    e.debug().unwrap_or_default()
                ));
                break;
            }
            gst::MessageView::Warning(w) => {
                ended
                    .warnings
                    .push(format!("{} {}", w.error(), w.debug().unwrap_or_default()))
            }
            gst::MessageView::Element(e) => {
                if let Some(s) = e.structure().filter(|s| s.name() == "homview-tracks") {
                    ended.messages.push(s.to_owned());
                }
            }
            _ => {}
        }
    }
    pipeline.set_state(gst::State::Null).unwrap();
    feeder.join().unwrap();
    let samples = std::mem::take(&mut *samples.lock().unwrap());
    (ended, samples)
}

fn push_all(
    buffers: Vec<gst::Buffer>,
    w: u32,
    h: u32,
) -> impl FnOnce(&gst_app::AppSrc, &Taken) + Send {
    move |src, _| {
        src.set_caps(Some(&caps(w, h)));
        for b in buffers {
            if src.push_buffer(b).is_err() {
                return;
            }
        }
        let _ = src.end_of_stream();
    }
}

/// Two results texts are equal; else the first line that differs.
fn same(got: &str, want: &str) {
    if got != want {
        let (g, w): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
        let k = (0..g.len().max(w.len()))
            .find(|&k| g.get(k) != w.get(k))
            .unwrap_or(0);
        let lo = k.saturating_sub(3);
        panic!(
            "rows differ first at line {} of {} / {}: {:?} against {:?}",
            k + 1,
            g.len(),
            w.len(),
            &g[lo..(k + 4).min(g.len())],
            &w[lo..(k + 4).min(w.len())]
        );
    }
}

fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("gsthomview-{name}-"))
        .tempdir()
        .unwrap()
}

fn results(dir: &Path) -> PathBuf {
    dir.join("results.txt")
}

#[test]
fn a_detections_file_gives_the_rows_of_the_command_line_byte_for_byte() {
    let root = scratch("file");
    let seq = sequence(root.path(), 601, 40);
    let want = cli_rows(&seq);
    let out = results(root.path());
    let det = seq.det_path.clone().unwrap();
    let (ended, samples) = run(
        &[
            ("detections", det.to_str().unwrap()),
            ("results", out.to_str().unwrap()),
        ],
        push_all(frames(&seq), seq.width, seq.height),
    );
    assert_eq!(ended.error, None);
    assert!(ended.warnings.is_empty(), "{:?}", ended.warnings);
    assert_eq!(samples.len(), 40, "every frame passed through");
    assert_eq!(ended.messages.len(), 40, "a message per frame");
    let got = std::fs::read_to_string(&out).unwrap();
    assert!(!want.is_empty());
    same(&got, &want);
    // The frames leave unchanged, with one meta per reported track carrying its id.
    let first = &frames(&seq)[5];
    let b = samples[5].buffer().unwrap();
    assert_eq!(
        b.map_readable().unwrap().as_slice(),
        first.map_readable().unwrap().as_slice()
    );
    let rows_5: Vec<&str> = want.lines().filter(|l| l.starts_with("6,")).collect();
    let ids: Vec<i32> = b
        .iter_meta::<VideoRegionOfInterestMeta>()
        .map(|m| m.param("object_id").unwrap().get::<i32>("id").unwrap())
        .collect();
    assert_eq!(ids.len(), rows_5.len());
    for l in rows_5 {
        let id: i32 = l.split(',').nth(1).unwrap().parse().unwrap();
        assert!(ids.contains(&id), "track {id} of frame 6 has no meta");
    }
}

#[test]
fn roi_metas_in_give_the_same_tracks_and_take_their_ids() {
    let root = scratch("metas");
    let seq = sequence(root.path(), 602, 30);
    // A detector's metas hold whole pixels: the expected rows are the command line's for the
    // same whole-pixel boxes.
    let dets: Vec<homview::Detection> = detections(&seq)
        .into_iter()
        .map(|mut d| {
            let (x, y) = (d.bbox.left.round().max(0.0), d.bbox.top.round().max(0.0));
            d.bbox.width = (d.bbox.left + d.bbox.width).round() - x;
            d.bbox.height = (d.bbox.top + d.bbox.height).round() - y;
            (d.bbox.left, d.bbox.top) = (x, y);
            d
        })
        .filter(|d| d.bbox.width >= 1.0 && d.bbox.height >= 1.0)
        .collect();
    let want = cli_rows_with(&seq, dets.clone());
    // One meta per detection, in the file's order, as gvadetect writes them.
    let mut buffers = frames(&seq);
    for (i, b) in buffers.iter_mut().enumerate() {
        let b = b.get_mut().unwrap();
        for d in dets.iter().filter(|d| d.frame as usize == i + 1) {
            let rect = (
                d.bbox.left as u32,
                d.bbox.top as u32,
                d.bbox.width as u32,
                d.bbox.height as u32,
            );
            let mut m = VideoRegionOfInterestMeta::add(b, "car", rect);
            m.add_param(
                gst::Structure::builder("detection")
                    .field("confidence", f64::from(d.score))
                    .field("label_id", d.class)
                    .build(),
            );
        }
    }
    let out = results(root.path());
    let (ended, samples) = run(
        &[("results", out.to_str().unwrap())],
        push_all(buffers, seq.width, seq.height),
    );
    assert_eq!(ended.error, None);
    assert_eq!(samples.len(), 30);
    let got = std::fs::read_to_string(&out).unwrap();
    same(&got, &want);
    let g = got.lines().count();
    // Every meta the tracker matched carries an id, and the frame's message lists it.
    let mut with_id = 0;
    for (s, msg) in samples.iter().zip(&ended.messages) {
        let ids: Vec<i32> = msg
            .get::<gst::Array>("ids")
            .unwrap()
            .iter()
            .map(|v| v.get::<i32>().unwrap())
            .collect();
        for m in s.buffer().unwrap().iter_meta::<VideoRegionOfInterestMeta>() {
            if let Some(p) = m.param("object_id") {
                let id = p.get::<i32>("id").unwrap();
                assert!(ids.contains(&id));
                let state = m.param("homview").unwrap().get::<String>("state").unwrap();
                assert!(
                    state == "tracked" || (state == "coasted" && m.roi_type() == "homview-track")
                );
                with_id += 1;
            }
        }
    }
    assert_eq!(with_id, g, "one meta with an id per row");
}

#[test]
fn a_size_change_resets_with_a_warning_and_a_bad_detections_file_is_an_error_on_the_bus() {
    let root = scratch("defects");
    let seq = sequence(root.path(), 603, 12);
    // 8 frames at 320x180, then 4 at 160x90 (the top-left quarter).
    let mut buffers = frames(&seq);
    let quarter: Vec<gst::Buffer> = buffers
        .split_off(8)
        .into_iter()
        .map(|b| {
            let m = b.map_readable().unwrap();
            let px = m.as_slice();
            let mut q = Vec::with_capacity(160 * 90 * 4);
            for y in 0..90 {
                q.extend_from_slice(&px[y * 320 * 4..y * 320 * 4 + 160 * 4]);
            }
            let mut nb = gst::Buffer::from_mut_slice(q);
            nb.get_mut().unwrap().set_pts(b.pts());
            nb
        })
        .collect();
    let (ended, samples) = run(&[], move |src, _| {
        src.set_caps(Some(&caps(320, 180)));
        for b in buffers {
            let _ = src.push_buffer(b);
        }
        src.set_caps(Some(&caps(160, 90)));
        for b in quarter {
            let _ = src.push_buffer(b);
        }
        let _ = src.end_of_stream();
    });
    assert_eq!(ended.error, None);
    assert_eq!(samples.len(), 12);
    assert!(
        ended
            .warnings
            .iter()
            .any(|w| w.contains("frame size changed from 320x180 to 160x90")),
        "{:?}",
        ended.warnings
    );
    // A malformed line: the pipeline stops with the element's error naming the file and line.
    let bad = root.path().join("bad.txt");
    std::fs::write(
        &bad,
        "1,-1,10,10,20,20,0.9,1,-1,-1\n2,-1,ten,10,20,20,0.9\n",
    )
    .unwrap();
    let (ended, _) = run(
        &[("detections", bad.to_str().unwrap())],
        push_all(frames(&seq), seq.width, seq.height),
    );
    let e = ended.error.expect("an error");
    assert!(e.starts_with("tracker: "), "{e}");
    assert!(e.contains("bad.txt:2:"), "{e}");
}

#[test]
fn two_pipelines_in_one_process_give_each_its_own_rows() {
    let root = scratch("two");
    let a = sequence(&root.path().join("a"), 605, 25);
    let b = sequence(&root.path().join("b"), 606, 25);
    let (want_a, want_b) = (cli_rows(&a), cli_rows(&b));
    let go = |seq: homview::io::Sequence, out: PathBuf| {
        std::thread::spawn(move || {
            let det = seq.det_path.clone().unwrap();
            let (ended, _) = run(
                &[
                    ("detections", det.to_str().unwrap()),
                    ("results", out.to_str().unwrap()),
                ],
                push_all(frames(&seq), seq.width, seq.height),
            );
            assert_eq!(ended.error, None);
            std::fs::read_to_string(out).unwrap()
        })
    };
    let ta = go(a, root.path().join("a.txt"));
    let tb = go(b, root.path().join("b.txt"));
    same(&ta.join().unwrap(), &want_a);
    same(&tb.join().unwrap(), &want_b);
}

#[test]
fn a_flush_starts_tracking_again_from_the_timestamps() {
    // Ten frames, a flush (as a seek makes), the same ten frames again: the second pass is a
    // fresh tracker on the same frames, so its messages equal the first pass's.
    let root = scratch("flush");
    let seq = sequence(root.path(), 607, 10);
    let det = seq.det_path.clone().unwrap();
    let (w, h) = (seq.width, seq.height);
    let (first, second) = (frames(&seq), frames(&seq));
    let (ended, samples) = run(
        &[("detections", det.to_str().unwrap())],
        move |src, taken| {
            src.set_caps(Some(&caps(w, h)));
            for b in first {
                let _ = src.push_buffer(b);
            }
            // The first pass through the sink before flushing (bounded: a minute).
            for _ in 0..6000 {
                if taken.lock().unwrap().len() >= 10 {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            src.send_event(gst::event::FlushStart::new());
            src.send_event(gst::event::FlushStop::new(true));
            for b in second {
                let _ = src.push_buffer(b);
            }
            let _ = src.end_of_stream();
        },
    );
    assert_eq!(ended.error, None);
    assert_eq!(samples.len(), 20);
    assert_eq!(ended.messages.len(), 20);
    let frame = |s: &gst::Structure| s.get::<u64>("frame").unwrap();
    for k in 0..10 {
        let (a, b) = (&ended.messages[k], &ended.messages[k + 10]);
        assert_eq!((frame(a), frame(b)), (k as u64 + 1, k as u64 + 1));
        assert_eq!(a.to_string(), b.to_string(), "frame {}", k + 1);
    }
}

/// The built plugin (`cargo build --release -p gst-homview`, as scripts/test.sh does before
/// these tests), in a folder of its own for GST_PLUGIN_PATH.
fn plugin_dir(root: &Path) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let so = exe
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libgsthomview.so");
    assert!(
        so.exists(),
        "{} is missing: run `cargo build --release -p gst-homview` first",
        so.display()
    );
    let dir = root.join("plugins");
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("libgsthomview.so");
    if !link.exists() {
        std::os::unix::fs::symlink(&so, link).unwrap();
    }
    dir
}

fn gst_tool(root: &Path, tool: &str) -> std::process::Command {
    let mut c = std::process::Command::new(tool);
    c.env("GST_PLUGIN_PATH", plugin_dir(root))
        .env("GST_REGISTRY", root.join("registry.bin"));
    c
}

#[test]
fn gst_inspect_finds_the_element_from_the_build() {
    let root = scratch("inspect");
    let o = gst_tool(root.path(), "gst-inspect-1.0")
        .arg("homviewtrack")
        .output()
        .expect("gst-inspect-1.0 (gstreamer1.0-tools) is installed");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for want in [
        "HomView tracker",
        "detections",
        "results",
        "raw-boxes",
        "NV12",
    ] {
        assert!(text.contains(want), "no {want:?} in:\n{text}");
    }
}

#[test]
fn gst_launch_tracks_an_h264_clip_as_well_as_the_command_line_tracks_its_frames() {
    let root = scratch("launch");
    let seq = sequence(root.path(), 608, 45);
    let clip = root.path().join("clip.mp4");
    let made = std::process::Command::new("ffmpeg")
        .args(["-loglevel", "error", "-framerate", "30", "-i"])
        .arg(seq.dir.join("img1/%06d.jpg"))
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p"])
        .arg(&clip)
        .status()
        .expect("ffmpeg is installed");
    assert!(made.success());
    let res = root.path().join("res");
    std::fs::create_dir_all(&res).unwrap();
    let out = res.join(format!("{}.txt", seq.name));
    let o = gst_tool(root.path(), "gst-launch-1.0")
        .arg("-q")
        .args(["filesrc", &format!("location={}", clip.display())])
        .args([
            "!",
            "decodebin",
            "!",
            "videoconvert",
            "!",
            "homviewtrack",
            "backend=cpu",
        ])
        .arg(format!(
            "detections={}",
            seq.det_path.as_ref().unwrap().display()
        ))
        .arg(format!("results={}", out.display()))
        .args(["!", "fakesink"])
        .output()
        .expect("gst-launch-1.0 (gstreamer1.0-tools) is installed");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Scored against the truth beside the command line on the JPEG frames: H.264 and the
    // decoder's colour conversion move pixels, so not byte for byte; HOTA within 3 points.
    let score = |dir: &Path| {
        homview::eval::evaluate_dirs(&homview::eval::EvalRequest {
            gt_root: root.path().to_path_buf(),
            res_dir: dir.to_path_buf(),
            seqs: Some(vec![seq.name.clone()]),
            protocol: Default::default(),
            allow_missing: false,
        })
        .unwrap()
        .combined
        .hota
    };
    let cli = root.path().join("cli");
    std::fs::create_dir_all(&cli).unwrap();
    std::fs::write(cli.join(format!("{}.txt", seq.name)), cli_rows(&seq)).unwrap();
    let (g, c) = (score(&res), score(&cli));
    assert!(c > 0.3, "the command line's HOTA {c}");
    assert!(
        (g - c).abs() < 0.03,
        "HOTA from H.264 through GStreamer {g} against {c}"
    );
}

#[test]
fn drawn_frames_are_what_the_command_line_s_renderer_draws() {
    // draw=true on RGBA frames: each frame leaves as `homview track --render` draws it (boxes,
    // labels, trails through the homographies), pixel for pixel; alpha untouched.
    let root = scratch("draw");
    let seq = sequence(root.path(), 609, 20);
    let (rows, to_prev) = cli_run(&seq, detections(&seq));
    let renderer = homview::render::Renderer::new(&rows, &to_prev, 30);
    let det = seq.det_path.clone().unwrap();
    let input = frames(&seq);
    let (ended, samples) = run(
        &[("detections", det.to_str().unwrap()), ("draw", "true")],
        push_all(frames(&seq), seq.width, seq.height),
    );
    assert_eq!(ended.error, None);
    assert_eq!(samples.len(), 20);
    let mut changed = 0;
    for (t, (s, b)) in samples.iter().zip(&input).enumerate() {
        let inp = b.map_readable().unwrap();
        let mut want = image::RgbImage::new(seq.width, seq.height);
        for (k, p) in want.pixels_mut().enumerate() {
            p.0 = [inp[4 * k], inp[4 * k + 1], inp[4 * k + 2]];
        }
        renderer.draw(t, &mut want);
        let out = s.buffer().unwrap().map_readable().unwrap();
        for (k, p) in want.pixels().enumerate() {
            assert_eq!(&out[4 * k..4 * k + 3], &p.0, "frame {} pixel {k}", t + 1);
            assert_eq!(out[4 * k + 3], inp[4 * k + 3], "alpha");
        }
        changed += (0..inp.len()).filter(|&k| inp[k] != out[k]).count();
    }
    assert!(changed > 1000, "{changed} bytes drawn");
}

#[test]
fn a_latency_holds_each_buffer_until_its_tracks_are_decided() {
    // latency=5: the rows of `homview track --online --latency 5`, byte for byte; every buffer
    // leaves, in order, with its own timestamp; some rows are filled in late.
    let root = scratch("latency");
    let seq = sequence(root.path(), 610, 40);
    let (rows, _) = cli_run_late(&seq, detections(&seq), 5);
    let want = homview::io::write::mot_results_text(&rows);
    let out = results(root.path());
    let det = seq.det_path.clone().unwrap();
    let (ended, samples) = run(
        &[
            ("detections", det.to_str().unwrap()),
            ("results", out.to_str().unwrap()),
            ("latency", "5"),
        ],
        push_all(frames(&seq), seq.width, seq.height),
    );
    assert_eq!(ended.error, None);
    same(&std::fs::read_to_string(&out).unwrap(), &want);
    assert_eq!(samples.len(), 40);
    let d = 1_000_000_000u64 / 30;
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(s.buffer().unwrap().pts().unwrap().nseconds(), d * k as u64);
    }
    let frames: Vec<u64> = ended
        .messages
        .iter()
        .map(|m| m.get::<u64>("frame").unwrap())
        .collect();
    assert_eq!(frames, (1..=40).collect::<Vec<u64>>());
    // Against the live path (latency 0) the late decision changed some rows.
    let live = homview::io::write::mot_results_text(&cli_run(&seq, detections(&seq)).0);
    assert_ne!(live, want);
}

#[test]
fn detections_streamed_through_a_fifo_keyed_by_time_give_the_rows_of_the_file() {
    // A detector writing one JSON line per frame, keyed by presentation time, into a FIFO:
    // the rows of the same detections read from a file.
    let root = scratch("fifo");
    let seq = sequence(root.path(), 611, 30);
    let dets = detections(&seq);
    let mut lines = Vec::new();
    let mut streamed = Vec::new();
    for f in 1..=30u32 {
        let mut boxes = Vec::new();
        for d in dets.iter().filter(|d| d.frame == f) {
            let (x, y) = (d.bbox.left, d.bbox.top);
            let (x2, y2) = (x + d.bbox.width, y + d.bbox.height);
            boxes.push(format!("[{x}, {y}, {x2}, {y2}, {}, {}]", d.score, d.class));
            let (s, _) = homview::Detection::from_corners(
                f,
                [x, y, x2, y2],
                f64::from(d.score),
                Some(f64::from(d.class)),
            )
            .unwrap();
            streamed.push(s);
        }
        let pts = (f - 1) as f64 / 30.0;
        lines.push(format!(
            "{{\"pts\": {pts}, \"detections\": [{}]}}",
            boxes.join(", ")
        ));
    }
    let want = cli_rows_with(&seq, streamed);
    let fifo = root.path().join("dets.fifo");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let path = fifo.clone();
    let detector = std::thread::spawn(move || {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new().write(true).open(path).unwrap();
        for l in lines {
            writeln!(f, "{l}").unwrap();
        }
    });
    let out = results(root.path());
    let (ended, samples) = run(
        &[
            ("detections", fifo.to_str().unwrap()),
            ("det-wait", "10000"),
            ("results", out.to_str().unwrap()),
        ],
        push_all(frames(&seq), seq.width, seq.height),
    );
    detector.join().unwrap();
    assert_eq!(ended.error, None);
    assert_eq!(samples.len(), 30);
    same(&std::fs::read_to_string(&out).unwrap(), &want);
}

#[test]
fn a_live_pipeline_is_told_the_latency_the_element_adds() {
    init();
    let pipeline = gst::Pipeline::new();
    let src = gst_app::AppSrc::builder()
        .format(gst::Format::Time)
        .is_live(true)
        .caps(&caps(64, 48))
        .build();
    src.set_property("min-latency", 0i64);
    let track = gst::ElementFactory::make("homviewtrack").build().unwrap();
    track.set_property("backend", "cpu");
    track.set_property("latency", 6u32);
    let sink = gst::ElementFactory::make("fakesink").build().unwrap();
    pipeline
        .add_many([src.upcast_ref(), &track, &sink])
        .unwrap();
    gst::Element::link_many([src.upcast_ref(), &track, &sink]).unwrap();
    pipeline.set_state(gst::State::Playing).unwrap();
    let d = gst::ClockTime::from_nseconds(1_000_000_000 / 30);
    for k in 0..3u64 {
        let mut b = gst::Buffer::from_mut_slice(vec![128u8; 64 * 48 * 4]);
        b.get_mut().unwrap().set_pts(d * k);
        src.push_buffer(b).unwrap();
    }
    // Wait (bounded: a minute) until the caps have reached the element.
    let sink_pad = track.static_pad("sink").unwrap();
    for _ in 0..6000 {
        if sink_pad.current_caps().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let mut q = gst::query::Latency::new();
    assert!(track.static_pad("src").unwrap().query(&mut q));
    let (live, min, _) = q.result();
    assert!(live);
    // Six frames at 30 fps: 200 ms.
    assert_eq!(min.nseconds(), 6 * 1_000_000_000 / 30);
    pipeline.set_state(gst::State::Null).unwrap();
}

/// The GPU engine (lavapipe in CI): `None`, said, when there is no adapter, and a failure when
/// `CI=true` (the suite must not skip it there).
fn gpu_engine() -> Option<&'static homview::Engine> {
    match homview::Engine::shared(homview::gpu::Backend::Gpu) {
        Ok(e) => Some(e),
        Err(e) => {
            assert!(
                std::env::var("CI").map_or(true, |v| v != "true"),
                "CI=true but no GPU adapter: {e}"
            );
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

#[test]
fn two_pipelines_on_a_gpu_share_its_submissions_and_keep_their_rows() {
    // On a GPU every homviewtrack of the process gathers its frames into shared submissions:
    // each pipeline's rows are those it gives alone.
    let Some(engine) = gpu_engine() else { return };
    let root = scratch("gpu-two");
    let a = sequence(&root.path().join("a"), 612, 20);
    let b = sequence(&root.path().join("b"), 613, 20);
    let go = |seq: &homview::io::Sequence, out: PathBuf| {
        let seq = seq.clone();
        std::thread::spawn(move || {
            let det = seq.det_path.clone().unwrap();
            let (ended, _) = run(
                &[
                    ("backend", "gpu"),
                    ("detections", det.to_str().unwrap()),
                    ("results", out.to_str().unwrap()),
                ],
                push_all(frames(&seq), seq.width, seq.height),
            );
            assert_eq!(ended.error, None);
            std::fs::read_to_string(out).unwrap()
        })
    };
    let counters = || {
        engine
            .compute()
            .gpu()
            .unwrap()
            .process_counters()
            .submissions
    };
    let before = counters();
    let alone_a = go(&a, root.path().join("a1.txt")).join().unwrap();
    let alone_b = go(&b, root.path().join("b1.txt")).join().unwrap();
    eprintln!(
        "{:.2} submissions a frame with one pipeline at a time",
        (counters() - before) as f64 / 40.0
    );
    let before = counters();
    let ta = go(&a, root.path().join("a2.txt"));
    let tb = go(&b, root.path().join("b2.txt"));
    same(&ta.join().unwrap(), &alone_a);
    same(&tb.join().unwrap(), &alone_b);
    eprintln!(
        "{:.2} submissions a frame with two pipelines at once",
        (counters() - before) as f64 / 40.0
    );
}

#[test]
fn settings_that_cannot_be_used_are_errors_on_the_bus_naming_them() {
    let root = scratch("settings");
    let seq = sequence(root.path(), 614, 3);
    let bad_toml = root.path().join("bad.toml");
    std::fs::write(&bad_toml, "[track]\nhigh_score = 7\n").unwrap();
    for (props, want) in [
        (vec![("backend", "quantum")], "backend \"quantum\""),
        (vec![("classes", "1,car")], "classes \"1,car\""),
        (vec![("config", bad_toml.to_str().unwrap())], "high_score"),
        (
            vec![("backend", "gpu"), ("adapter", "no-such-adapter-anywhere")],
            "no-such-adapter-anywhere",
        ),
    ] {
        let (ended, _) = run(&props, push_all(frames(&seq), seq.width, seq.height));
        let e = ended.error.unwrap_or_else(|| panic!("{props:?}: no error"));
        assert!(e.starts_with("tracker: "), "{e}");
        assert!(e.contains(want), "{props:?}: {e}");
    }
}

#[test]
fn without_homographies_or_appearance_the_pixels_are_not_needed_and_the_rows_stay_the_cli_s() {
    // ByteTrack's association (hmf and vcil off, as --no-hmf --no-vcil): nothing looks at the
    // pixels, the element does not convert them, and the rows are the command line's with the
    // same settings file.
    let root = scratch("nopixels");
    let seq = sequence(root.path(), 615, 25);
    let toml = root.path().join("bytetrack.toml");
    std::fs::write(&toml, "[track]\nhmf = false\nvcil = false\n").unwrap();
    let config = homview::Config::from_toml_file(&toml).unwrap();
    let want =
        homview::io::write::mot_results_text(&cli_run_with(&seq, detections(&seq), 0, &config).0);
    let out = results(root.path());
    let det = seq.det_path.clone().unwrap();
    let (ended, _) = run(
        &[
            ("config", toml.to_str().unwrap()),
            ("detections", det.to_str().unwrap()),
            ("results", out.to_str().unwrap()),
        ],
        push_all(frames(&seq), seq.width, seq.height),
    );
    assert_eq!(ended.error, None);
    same(&std::fs::read_to_string(&out).unwrap(), &want);
    assert_ne!(want, cli_rows(&seq), "the settings changed the tracking");
}

#[test]
fn gst_launch_on_a_lossless_h264_clip_gives_the_command_line_s_rows_byte_for_byte() {
    // `filesrc ! decodebin ! videoconvert ! homviewtrack` against `homview track clip.mp4
    // --online [--latency 5] --det ...` on the same clip: lossless RGB H.264 (libx264rgb -qp
    // 0), so both decoders give the same pixels, and the rows are equal byte for byte.
    let root = scratch("lossless");
    let seq = sequence(root.path(), 616, 30);
    let clip = root.path().join("clip.mp4");
    let made = std::process::Command::new("ffmpeg")
        .args(["-loglevel", "error", "-framerate", "30", "-i"])
        .arg(seq.dir.join("img1/%06d.jpg"))
        .args(["-c:v", "libx264rgb", "-qp", "0", "-preset", "ultrafast"])
        .arg(&clip)
        .status()
        .expect("ffmpeg is installed");
    assert!(made.success());
    // The command line's video path: the clip decoded by ffmpeg, its detections the sequence's.
    let video = homview::io::Sequence::open(&clip).unwrap();
    for latency in [0usize, 5] {
        let want = homview::io::write::mot_results_text(
            &cli_run_with(&video, detections(&seq), latency, &Default::default()).0,
        );
        let out = root.path().join(format!("gst-{latency}.txt"));
        let o = gst_tool(root.path(), "gst-launch-1.0")
            .arg("-q")
            .args(["filesrc", &format!("location={}", clip.display())])
            .args([
                "!",
                "decodebin",
                "!",
                "videoconvert",
                "!",
                "homviewtrack",
                "backend=cpu",
            ])
            .arg(format!("latency={latency}"))
            .arg(format!(
                "detections={}",
                seq.det_path.as_ref().unwrap().display()
            ))
            .arg(format!("results={}", out.display()))
            .args(["!", "fakesink"])
            .output()
            .expect("gst-launch-1.0 (gstreamer1.0-tools) is installed");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(want.lines().count() > 300);
        same(&std::fs::read_to_string(&out).unwrap(), &want);
    }
}
