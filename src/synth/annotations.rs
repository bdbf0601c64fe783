//! The files a synthetic sequence's truth and detections go into: `gt/gt.txt`,
//! `det/det.txt`, `homography.txt` and `seqinfo.ini`, from the frames the writer rendered.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::camera::{Camera, Pose};
use super::config::{SynthConfig, SynthSummary};
use super::detector::{detect, Truth};
use super::objects::Object;
use super::render::Visible;
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::io::IoError;
use crate::io::SeqInfo;

use super::writer::SYNTH_MARKER;

/// Writes gt.txt, det.txt, homography.txt and seqinfo.ini from the rendered frames.
pub(super) fn write_annotations(
    cfg: &SynthConfig,
    dir: &Path,
    camera: &Camera,
    poses: &[Pose],
    (recurring, clutter): (&[Object], &[Object]),
    visible: &[Vec<Visible>],
) -> Result<SynthSummary, IoError> {
    use std::fmt::Write as _;
    // Track ids in order of first appearance.
    let mut id_of: std::collections::HashMap<usize, u32> = Default::default();
    let mut gt = String::new();
    let mut det = String::new();
    let (mut gt_rows, mut det_rows) = (0usize, 0usize);
    let (mut min_objects, mut max_objects) = (usize::MAX, 0usize);
    let mut det_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x646574);
    // The hard detector's occlusion runs draw from their own generator, so the standard
    // detector's draws (and its sequences) stay as they were.
    let mut occl_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6f63636c);
    let mut occluded: std::collections::HashMap<usize, u32> = Default::default();
    // The correlated detector noise (`det_bias`): its own generator too, one drifting bias
    // per object.
    let mut bias_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x62696173);
    let mut biases: std::collections::HashMap<usize, [f64; 4]> = Default::default();
    // The weak detector's persistent errors (`weak_persist`): their own generator as well.
    let mut persist = (cfg.weak_persist > 0.0)
        .then(|| crate::synth::detector::Persistent::new(cfg.weak_persist, cfg.seed ^ 0x70657273));
    let (white, correlated) = ((1.0 - cfg.det_bias).sqrt(), cfg.det_bias.sqrt());
    for (i, vis) in visible.iter().enumerate() {
        let frame = i as u32 + 1;
        let mut vis = vis.clone();
        vis.sort_by_key(|v| v.object);
        min_objects = min_objects.min(vis.len());
        max_objects = max_objects.max(vis.len());
        let mut truths = Vec::with_capacity(vis.len());
        for v in &vis {
            let next = id_of.len() as u32 + 1;
            let id = *id_of.entry(v.object).or_insert(next);
            let b = v.bbox;
            writeln!(
                gt,
                "{frame},{id},{:.2},{:.2},{:.2},{:.2},1,{},{:.3}",
                b.left, b.top, b.width, b.height, v.class, v.visibility
            )
            .expect("string write");
            gt_rows += 1;
            let small = b.width.min(b.height);
            if (cfg.hard_detector || cfg.weak_detector)
                && crate::synth::detector::occlusion_misses(
                    &mut occl_rng,
                    &mut occluded,
                    v.object,
                    small,
                )
            {
                continue;
            }
            let bias = if cfg.det_bias > 0.0 {
                let next = crate::synth::detector::drift_bias(
                    &mut bias_rng,
                    biases.get(&v.object).copied(),
                );
                biases.insert(v.object, next);
                next.map(|x| correlated * x)
            } else {
                [0.0; 4]
            };
            truths.push(Truth {
                object: v.object,
                bbox: b,
                visibility: v.visibility,
                class: v.class,
                bias,
            });
        }
        let fps: Vec<BoxLTWH> = recurring
            .iter()
            .filter_map(|o| projected_box(camera, &poses[i], o))
            .collect();
        let dets = if cfg.crowd {
            crate::synth::detector::detect_every(&mut det_rng, frame, &truths, white)
        } else if cfg.weak_detector {
            let places: Vec<(usize, BoxLTWH)> = clutter
                .iter()
                .enumerate()
                .filter_map(|(k, o)| projected_box(camera, &poses[i], o).map(|b| (k, b)))
                .collect();
            crate::synth::detector::detect_weak(
                &mut det_rng,
                frame,
                &truths,
                &places,
                (camera.width, camera.height),
                white,
                cfg.weak_scores,
                cfg.weak_shifted,
                cfg.weak_loose,
                persist.as_mut(),
            )
        } else {
            detect(
                &mut det_rng,
                frame,
                &truths,
                &fps,
                camera.width,
                camera.height,
                if cfg.hard_detector { 1.5 } else { 0.0 },
                white,
            )
        };
        for d in dets {
            let b = d.bbox;
            writeln!(
                det,
                "{frame},-1,{:.2},{:.2},{:.2},{:.2},{:.3},{},-1,-1",
                b.left, b.top, b.width, b.height, d.score, d.class
            )
            .expect("string write");
            det_rows += 1;
        }
    }
    let homographies: Vec<Homography> = poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            if i == 0 {
                Homography::identity()
            } else {
                let prev = camera.ground_to_image(&poses[i - 1]);
                let cur = camera.ground_to_image(pose);
                cur.after(&prev.inverse().expect("camera above ground"))
            }
        })
        .collect();
    let homs = crate::io::mot::homography_txt(&homographies, 17);
    let info = SeqInfo {
        name: cfg.name(),
        im_dir: "img1".into(),
        frame_rate: Some(cfg.fps as f32),
        length: cfg.frames as u32,
        width: Some(cfg.width),
        height: Some(cfg.height),
        im_ext: ".jpg".into(),
    };
    let write = |p: PathBuf, s: &str| std::fs::write(&p, s).map_err(|e| IoError::file(&p, e));
    write(dir.join("gt").join("gt.txt"), &gt)?;
    write(dir.join("det").join("det.txt"), &det)?;
    write(dir.join("homography.txt"), &homs)?;
    write(dir.join("seqinfo.ini"), &info.to_ini())?;
    write(
        dir.join(SYNTH_MARKER),
        "made by homview synth: `homview synth` may replace this folder\n",
    )?;
    Ok(SynthSummary {
        dir: dir.to_path_buf(),
        frames: cfg.frames,
        gt_rows,
        det_rows,
        ids: id_of.len(),
        min_objects: if min_objects == usize::MAX {
            0
        } else {
            min_objects
        },
        max_objects,
        poses: poses.to_vec(),
        camera: *camera,
    })
}

/// Image box of an object (unrendered, e.g. a recurring false alarm), clipped; `None` outside.
fn projected_box(camera: &Camera, pose: &Pose, o: &Object) -> Option<BoxLTWH> {
    let mut pts = Vec::with_capacity(8);
    for c in o.corners() {
        pts.push(camera.project(pose, &c)?);
    }
    let (w, h) = (camera.width as f64, camera.height as f64);
    let [x0, y0, x1, y1] = crate::geometry::boxes::bounds_of(pts.iter().copied());
    let (x0, y0, x1, y1) = (x0.max(0.0), y0.max(0.0), x1.min(w), y1.min(h));
    (x1 - x0 >= 3.0 && y1 - y0 >= 3.0).then_some(BoxLTWH {
        left: x0,
        top: y0,
        width: x1 - x0,
        height: y1 - y0,
    })
}
