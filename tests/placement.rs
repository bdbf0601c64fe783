//! Box placement (`track.filtered_boxes`): the filtered box online, the fixed-lag smoother of
//! a latency window and the smoother over whole tracks offline each place a jittered box
//! closer to the truth than the detections do, and under a panning camera the smoothed path
//! is straight in the stabilized view.

use homview::detection::{Detection, TrackRow};
use homview::geometry::{BoxLTWH, Homography, Ltrb};
use homview::run::latency::LatencyWindow;
use homview::run::smooth::smooth_rows;
use homview::track::{Track, TrackerConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const IMAGE: (f32, f32) = (960.0, 540.0);

fn config() -> TrackerConfig {
    TrackerConfig {
        filtered_boxes: true,
        ..Default::default()
    }
}

/// A standard normal draw.
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(1e-12..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The true box of frame `t`: 48 x 32 px, moving 3 px right and 1 px down a frame.
fn truth(t: usize) -> Ltrb {
    let (x, y) = (200.0 + 3.0 * t as f32, 150.0 + 1.0 * t as f32);
    [x, y, x + 48.0, y + 32.0]
}

/// The truth with white jitter (each side's std `sigma` px).
fn jittered(b: &Ltrb, sigma: f64, rng: &mut ChaCha8Rng) -> Ltrb {
    std::array::from_fn(|k| b[k] + (sigma * gauss(rng)) as f32)
}

/// Root mean square of the side errors of `boxes` (frame, box) against the truth `at`.
fn rms(boxes: &[(usize, Ltrb)], at: impl Fn(usize) -> Ltrb) -> f64 {
    let mut sum = 0.0;
    for (t, b) in boxes {
        let g = at(*t);
        sum += (0..4).map(|k| ((b[k] - g[k]) as f64).powi(2)).sum::<f64>();
    }
    (sum / (4 * boxes.len()).max(1) as f64).sqrt()
}

fn row(t: usize, b: &Ltrb) -> TrackRow {
    TrackRow {
        frame: t as u32 + 1,
        id: 1,
        bbox: BoxLTWH::from_ltrb(b),
        score: 0.9,
        class: 4,
    }
}

fn detection(t: usize, b: &Ltrb) -> Detection {
    Detection {
        frame: t as u32 + 1,
        bbox: BoxLTWH::from_ltrb(b),
        score: 0.9,
        class: 4,
    }
}

fn detections(frames: usize, sigma: f64, seed: u64) -> Vec<Ltrb> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..frames)
        .map(|t| jittered(&truth(t), sigma, &mut rng))
        .collect()
}

fn boxes_of(rows: &[TrackRow]) -> Vec<(usize, Ltrb)> {
    rows.iter()
        .map(|r| (r.frame as usize - 1, r.bbox.to_ltrb()))
        .collect()
}

#[test]
fn the_offline_smoother_halves_the_error_of_white_jitter() {
    let frames = 80;
    let to_prev = vec![Homography::identity(); frames];
    let noise = config().smoother_noise().unwrap();
    for seed in [1, 2, 3] {
        let dets = detections(frames, 2.0, seed);
        let raw: Vec<(usize, Ltrb)> = dets.iter().copied().enumerate().collect();
        let rows: Vec<TrackRow> = raw.iter().map(|(t, b)| row(*t, b)).collect();
        let out = smooth_rows(rows, &vec![true; frames], &to_prev, 30, false, IMAGE, noise);
        assert_eq!(out.len(), frames);
        let (before, after) = (rms(&raw, truth), rms(&boxes_of(&out), truth));
        eprintln!("offline, seed {seed}: {after:.3} px vs the detections' {before:.3}");
        assert!(
            after < 0.5 * before,
            "seed {seed}: {after:.3} vs raw {before:.3} px"
        );
    }
}

/// `tracks_at(t)`: track 1 matched to its jittered detection in frame t.
fn track_at(t: usize, b: &Ltrb) -> Track {
    let mut tr = Track::tentative(&detection(t, b), *b, t);
    tr.id = 1;
    tr.detection = Some(0);
    tr
}

#[test]
fn the_fixed_lag_smoother_of_a_latency_window_beats_the_detections() {
    let frames = 80;
    let dets = detections(frames, 2.0, 7);
    let run = |cfg: &TrackerConfig| {
        let mut w = LatencyWindow::new(10, 30, (IMAGE.0 as f64, IMAGE.1 as f64))
            .with_placement(cfg.smoother_noise());
        let mut out = Vec::new();
        for (t, b) in dets.iter().enumerate() {
            out.extend(
                w.push(t, Homography::identity(), &[track_at(t, b)])
                    .into_iter()
                    .flatten(),
            );
        }
        out.extend(w.finish().into_iter().flatten());
        out
    };
    let raw = run(&TrackerConfig {
        filtered_boxes: false,
        ..Default::default()
    });
    let placed = run(&config());
    assert_eq!((raw.len(), placed.len()), (frames, frames));
    let (before, after) = (rms(&boxes_of(&raw), truth), rms(&boxes_of(&placed), truth));
    eprintln!("latency 10: {after:.3} px vs the detections' {before:.3}");
    assert!(after < 0.6 * before, "{after:.3} vs raw {before:.3} px");
    // The raw window gives the detections back as they were.
    for (r, d) in raw.iter().zip(&dets) {
        assert_eq!(r.bbox, BoxLTWH::from_ltrb(d));
    }
}

#[test]
fn the_online_filtered_box_beats_the_detections_and_a_first_box_is_the_detection() {
    let frames = 80;
    let dets = detections(frames, 2.0, 11);
    let cfg = config();
    let mut tr = Track::tentative(&detection(0, &dets[0]), dets[0], 0);
    assert_eq!(
        tr.reported, dets[0],
        "a track of one detection is reported as detected"
    );
    let mut next_id = 1;
    let mut reported = Vec::new();
    for (t, b) in dets.iter().enumerate().skip(1) {
        let h = Homography::identity();
        tr.update(&detection(t, b), *b, t, &h, Some(IMAGE), &cfg, &mut next_id);
        assert_eq!(tr.bbox, *b, "association keeps the detection");
        reported.push((t, tr.reported));
    }
    // Past the filter's start-up (a causal filter cannot average the future).
    let settled: Vec<(usize, Ltrb)> = reported.iter().copied().filter(|(t, _)| *t >= 10).collect();
    let raw: Vec<(usize, Ltrb)> = (10..frames).map(|t| (t, dets[t])).collect();
    let (before, after) = (rms(&raw, truth), rms(&settled, truth));
    eprintln!("online: {after:.3} px vs the detections' {before:.3}");
    assert!(after < 0.85 * before, "{after:.3} vs raw {before:.3} px");
}

#[test]
fn under_a_panning_camera_the_smoothed_path_is_straight_in_the_stabilized_view() {
    // The camera pans by an uneven, jerky amount each frame; the object moves straight at
    // constant speed on the ground. In frame t the ground point p is seen at p - pan(t).
    let frames = 70;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut pan = vec![(0.0f64, 0.0f64); frames];
    for t in 1..frames {
        let (dx, dy) = (6.0 + 4.0 * gauss(&mut rng), 2.0 * gauss(&mut rng));
        pan[t] = (pan[t - 1].0 + dx, pan[t - 1].1 + dy);
    }
    // H(t-1 -> t): a point moves by -(pan(t) - pan(t-1)).
    let to_prev: Vec<Homography> = (0..frames)
        .map(|t| {
            let (dx, dy) = if t == 0 {
                (0.0, 0.0)
            } else {
                (pan[t].0 - pan[t - 1].0, pan[t].1 - pan[t - 1].1)
            };
            Homography::from_rows([[1.0, 0.0, -dx], [0.0, 1.0, -dy], [0.0, 0.0, 1.0]])
        })
        .collect();
    let ground = |t: usize| -> Ltrb {
        let (x, y) = (300.0 + 4.0 * t as f32, 200.0 + 0.5 * t as f32);
        [x, y, x + 40.0, y + 30.0]
    };
    let image_box = |t: usize, b: &Ltrb| -> Ltrb {
        let (px, py) = (pan[t].0 as f32, pan[t].1 as f32);
        [b[0] - px, b[1] - py, b[2] - px, b[3] - py]
    };
    let big = (1e6f32, 1e6f32);
    let rows: Vec<TrackRow> = (0..frames)
        .map(|t| row(t, &jittered(&image_box(t, &ground(t)), 2.0, &mut rng)))
        .collect();
    let noise = config().smoother_noise().unwrap();
    let out = smooth_rows(
        rows.clone(),
        &vec![true; frames],
        &to_prev,
        30,
        false,
        big,
        noise,
    );
    // Back into the ground's coordinates (the stabilized view): p = image + pan(t).
    let stabilized = |rs: &[TrackRow]| -> Vec<(f64, f64)> {
        rs.iter()
            .map(|r| {
                let t = r.frame as usize - 1;
                let b = r.bbox.to_ltrb();
                let (cx, cy) = (0.5 * (b[0] + b[2]) as f64, 0.5 * (b[1] + b[3]) as f64);
                (cx + pan[t].0, cy + pan[t].1)
            })
            .collect()
    };
    // Residual from the best straight line at constant speed (least squares in t).
    let off_line = |path: &[(f64, f64)]| -> f64 {
        let n = path.len() as f64;
        let ts: Vec<f64> = (0..path.len()).map(|t| t as f64).collect();
        let tm = ts.iter().sum::<f64>() / n;
        let stt: f64 = ts.iter().map(|t| (t - tm).powi(2)).sum();
        let mut sum = 0.0;
        for axis in 0..2 {
            let v: Vec<f64> = path
                .iter()
                .map(|p| if axis == 0 { p.0 } else { p.1 })
                .collect();
            let vm = v.iter().sum::<f64>() / n;
            let slope = ts
                .iter()
                .zip(&v)
                .map(|(t, x)| (t - tm) * (x - vm))
                .sum::<f64>()
                / stt;
            sum += ts
                .iter()
                .zip(&v)
                .map(|(t, x)| (x - (vm + slope * (t - tm))).powi(2))
                .sum::<f64>();
        }
        (sum / (2.0 * n)).sqrt()
    };
    let (raw, smoothed) = (off_line(&stabilized(&rows)), off_line(&stabilized(&out)));
    assert!(
        smoothed < 0.4 * raw,
        "{smoothed:.3} px off a straight line vs raw {raw:.3}"
    );
    // Smoothing in the image instead (no homographies) follows the camera's jerks.
    let identity = vec![Homography::identity(); frames];
    let in_image = smooth_rows(rows, &vec![true; frames], &identity, 30, false, big, noise);
    let image_only = off_line(&stabilized(&in_image));
    eprintln!(
        "off the line: raw {raw:.3}, smoothed {smoothed:.3}, in the image {image_only:.3} px"
    );
    assert!(
        image_only > 2.0 * smoothed,
        "smoothed in the image {image_only:.3} px vs in the stabilized view {smoothed:.3}"
    );
}
