//! `homview synth`: simulates a flight, renders its frames on worker threads and writes the
//! sequence folder (seqinfo.ini, img1/, gt/gt.txt, det/det.txt, homography.txt). The folder is
//! built under a temporary name and renamed into place when complete.

use std::path::Path;
use std::sync::mpsc;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::buildings::{place_buildings, Building};
use super::camera::{Camera, Pose};
use super::config::{SynthConfig, SynthSummary};
use super::flight::poses;
use super::objects::{change_at_random, spawn, step, Object};
use super::render::{render, Canopy, Visible};
use super::texture::{GroundTexture, RoadGrid};
use super::traffic::{spawn_traffic, step_traffic};
use crate::io::IoError;

/// Marks a sequence folder as made by `homview synth` (only such folders are replaced).
pub const SYNTH_MARKER: &str = ".homview-synth";

/// Ground points of the image corners: the frame's footprint.
fn footprint(camera: &Camera, pose: &Pose) -> [(f64, f64); 4] {
    let ginv = camera
        .ground_to_image(pose)
        .inverse()
        .expect("camera above ground");
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut out = [(0.0, 0.0); 4];
    for (k, (u, v)) in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)].iter().enumerate() {
        let p = ginv.0 * Vector3::new(*u, *v, 1.0);
        out[k] = (p.x / p.z, p.y / p.z);
    }
    out
}

struct Rendered {
    index: usize,
    visible: Vec<Visible>,
    result: Result<(), IoError>,
}

/// Generates one sequence into `out_root/<name>/`, replacing any previous one of that name.
pub fn generate(cfg: &SynthConfig, out_root: &Path) -> Result<SynthSummary, IoError> {
    generate_with_progress(cfg, out_root, &|_, _| {})
}

/// As [`generate`], calling `progress` with (frames rendered, frames in all) from a worker
/// thread as frames are done.
pub fn generate_with_progress(
    cfg: &SynthConfig,
    out_root: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SynthSummary, IoError> {
    if cfg.frames == 0 || cfg.width < 64 || cfg.height < 48 {
        return Err(IoError::invalid(
            out_root,
            format!(
                "need at least 1 frame and 64x48 pixels, got {} frames of {}x{}",
                cfg.frames, cfg.width, cfg.height
            ),
        ));
    }
    let name = cfg.name();
    let final_dir = out_root.join(&name);
    if final_dir.exists() && !final_dir.join(SYNTH_MARKER).exists() && !cfg.force {
        return Err(IoError::invalid(
            &final_dir,
            "exists and was not made by homview synth: refusing to replace it (--force replaces it)",
        ));
    }
    remove_stale_temp_dirs(out_root, &name);
    let tmp_dir = out_root.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp_dir);
    for sub in ["img1", "gt", "det"] {
        let d = tmp_dir.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| IoError::file(&d, e))?;
    }
    let result = generate_into(cfg, &tmp_dir, progress);
    match result {
        Ok(mut summary) => {
            if final_dir.exists() {
                std::fs::remove_dir_all(&final_dir).map_err(|e| IoError::file(&final_dir, e))?;
            }
            std::fs::rename(&tmp_dir, &final_dir).map_err(|e| IoError::file(&final_dir, e))?;
            summary.dir = final_dir;
            Ok(summary)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp_dir);
            Err(e)
        }
    }
}

/// Removes `.<name>.tmp-<pid>` folders of killed `homview synth` runs (our naming; a live
/// process's folder is left alone).
fn remove_stale_temp_dirs(root: &Path, name: &str) {
    let Ok(rd) = std::fs::read_dir(root) else {
        return;
    };
    let prefix = format!(".{name}.tmp-");
    for e in rd.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !crate::io::write::process_alive(pid) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

fn generate_into(
    cfg: &SynthConfig,
    dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SynthSummary, IoError> {
    let camera = Camera::with_hfov(cfg.width, cfg.height, cfg.hfov_deg);
    // A faster flight plays the scripted motion at a lower frame rate (objects keep theirs); a
    // lower one scales every altitude.
    let mut poses = poses(
        cfg.preset,
        cfg.seed,
        cfg.frames,
        cfg.fps / cfg.speed,
        camera.vfov(),
    );
    if cfg.altitude != 1.0 {
        // Never lower than 8 m above the tallest roof.
        let floor = if cfg.buildings {
            cfg.building_heights().1 + 8.0
        } else {
            5.0
        };
        for p in poses.iter_mut() {
            p.position.z = (p.position.z * cfg.altitude).max(floor);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_mul(0x9e37_79b9) ^ cfg.preset as u64);

    // The region the flight sees, and the mean area of one frame's footprint.
    let feet: Vec<[(f64, f64); 4]> = poses.iter().map(|p| footprint(&camera, p)).collect();
    let mut region = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut mean_area = 0.0;
    for f in &feet {
        for p in f {
            region[0] = region[0].min(p.0);
            region[1] = region[1].max(p.0);
            region[2] = region[2].min(p.1);
            region[3] = region[3].max(p.1);
        }
        mean_area += super::render::polygon_area(f) / feet.len() as f64;
    }
    let margin = 40.0;
    let region = [
        region[0] - margin,
        region[1] + margin,
        region[2] - margin,
        region[3] + margin,
    ];
    let region_area = (region[1] - region[0]) * (region[3] - region[2]);
    let roads = RoadGrid {
        spacing: rng.random_range(50.0..80.0),
        x0: rng.random_range(-30.0..30.0),
        y0: rng.random_range(-30.0..30.0),
    };
    // Objects per frame in view, like VisDrone; far parts of oblique views hold many tiny ones
    // that are missed, so spawn for somewhat more.
    // (The walking camera's street: 12-25 people in its much smaller view.)
    let street = cfg.preset == super::Preset::Walk;
    let drawn = match street {
        true => rng.random_range(12.0..25.0),
        false => rng.random_range(45.0..100.0),
    };
    let per_frame = cfg.density.unwrap_or(drawn);
    // Up to 200,000 objects, so `--density` reaches thousands per frame over a long flight.
    let count = ((per_frame * region_area / mean_area.max(1.0)) as usize).clamp(20, 200_000);
    let mut objects = if cfg.crowd {
        // Static: as many as the density asks for, without the moving scene's clamp.
        let count = (per_frame * region_area / mean_area.max(1.0)) as usize;
        super::objects::spawn_crowd(
            cfg.seed,
            region,
            count.clamp(20, 2_000_000),
            cfg.crowd_moving,
        )
    } else if cfg.traffic {
        spawn_traffic(cfg.seed, &roads, region, count)
    } else if street {
        let along = poses.first().map_or(0.0, |p| p.yaw);
        super::objects::spawn_people(cfg.seed, region, count, along)
    } else {
        spawn(cfg.seed, &roads, region, count)
    };
    // Trees (traffic scene): about one crown per 900 m^2, on the roadside and over the roads.
    let canopies: Vec<Canopy> = if cfg.traffic {
        super::traffic::place_trees(cfg.seed, region)
    } else {
        Vec::new()
    };
    // Buildings, from their own seeded draws; nothing starts inside one.
    let buildings: Vec<Building> = if cfg.buildings {
        place_buildings(
            cfg.seed,
            &roads,
            region,
            cfg.building_heights(),
            cfg.dense_buildings,
        )
    } else {
        Vec::new()
    };
    if !buildings.is_empty() {
        objects.retain(|o| !buildings.iter().any(|b| b.covers(o.x, o.y, 1.5)));
    }
    // Drawn only for the traffic scene, so the default scene's draws stay as they were.
    let light_phase = if cfg.traffic {
        rng.random_range(0.0..18.0)
    } else {
        0.0
    };
    let recurring: Vec<Object> = (0..rng.random_range(4..10))
        .map(|_| {
            let mut o = objects[0];
            o.x = rng.random_range(region[0]..region[1]);
            o.y = rng.random_range(region[2]..region[3]);
            o.length = 2.0;
            o.width = 2.0;
            o.height = 1.2;
            o
        })
        .collect();
    // The weak detector's clutter: static places on the ground, sized like the objects, that
    // it fires on again and again (drawn from their own generator, so every other scene's
    // draws stay as they were).
    let clutter: Vec<Object> = if cfg.weak_detector {
        let mut r = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x636c_7574);
        // Nearly as many places as objects: most of a weak detector's false boxes.
        // Ranked scores (SSDLite on tiles): 1.6 times as many, most of them scored low.
        let per_object = match cfg.weak_scores {
            crate::synth::WeakScores::Flat => 1.0,
            crate::synth::WeakScores::Ranked => 1.6,
        };
        let n = (objects.len() as f64 * r.random_range(0.6..0.9) * per_object) as usize;
        (0..n)
            .map(|_| {
                let mut o = objects[r.random_range(0..objects.len())];
                o.x = r.random_range(region[0]..region[1]);
                o.y = r.random_range(region[2]..region[3]);
                o
            })
            .collect()
    } else {
        Vec::new()
    };
    let texture = GroundTexture::new(cfg.seed, roads, cfg.ground);

    // Render on worker threads while this thread simulates; a collector gathers the results.
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(2)
        .clamp(1, 4);
    let mut sim_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x73_696d);
    let mut erratic_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x65_7272);
    let dt = 1.0 / cfg.fps;
    let (visible_per_frame, first_error) = std::thread::scope(|s| {
        let (job_tx, job_rx) = mpsc::sync_channel::<(usize, Vec<Object>, Vec<usize>)>(workers * 2);
        let job_rx = std::sync::Arc::new(std::sync::Mutex::new(job_rx));
        let (res_tx, res_rx) = mpsc::channel::<Rendered>();
        for _ in 0..workers {
            let job_rx = job_rx.clone();
            let res_tx = res_tx.clone();
            let (camera, poses, texture) = (&camera, &poses, &texture);
            let scenery = (canopies.as_slice(), buildings.as_slice());
            s.spawn(move || loop {
                let job = job_rx.lock().unwrap_or_else(|p| p.into_inner()).recv();
                let Ok((index, objs, original)) = job else {
                    return;
                };
                let noise_seed = cfg.seed ^ ((index as u64) << 20) ^ 0x5eed;
                let mut frame = render(camera, &poses[index], texture, &objs, scenery, noise_seed);
                if cfg.ground == super::texture::Ground::Night {
                    super::render::darken_with_noise(&mut frame.rgb, noise_seed);
                }
                let mut quality = cfg.jpeg_quality;
                if cfg.degrade {
                    // Exposure drifts and jumps; blur follows the image motion of the centre.
                    let t = index as f64 / cfg.fps;
                    let gain = (1.0
                        + 0.25 * (0.7 * t).sin()
                        + 0.15 * (2.3 * t + 1.0).sin().signum() * ((index / 17) % 2) as f64)
                        as f32;
                    let prev = &poses[index.saturating_sub(1)];
                    let (cx, cy) = (camera.width as f64 / 2.0, camera.height as f64 / 2.0);
                    let g0 = camera.ground_to_image(prev);
                    let g1 = camera.ground_to_image(&poses[index]);
                    let blur = g1
                        .inverse()
                        .and_then(|inv| g0.after(&inv).apply(cx, cy))
                        .map(|p| (0.6 * (cx - p.0), 0.6 * (cy - p.1)))
                        .unwrap_or((0.0, 0.0));
                    super::render::degrade(
                        &mut frame.rgb,
                        camera.width as usize,
                        camera.height as usize,
                        gain,
                        blur,
                    );
                    quality = 35;
                }
                let path = dir.join("img1").join(format!("{:06}.jpg", index + 1));
                let result = write_jpeg(&path, &frame.rgb, camera.width, camera.height, quality);
                let visible = frame
                    .visible
                    .into_iter()
                    .map(|mut v| {
                        v.object = original[v.object];
                        v
                    })
                    .collect();
                if res_tx
                    .send(Rendered {
                        index,
                        visible,
                        result,
                    })
                    .is_err()
                {
                    return;
                }
            });
        }
        // Only the workers hold the job queue now: if they all stop, sends fail (no hang).
        drop(job_rx);
        drop(res_tx);
        let collector = s.spawn(move || {
            let mut per_frame: Vec<Vec<Visible>> = vec![Vec::new(); cfg.frames];
            let mut first_error = None;
            for (done, r) in res_rx.into_iter().enumerate() {
                progress(done + 1, cfg.frames);
                if let Err(e) = r.result {
                    first_error.get_or_insert(e);
                }
                per_frame[r.index] = r.visible;
            }
            (per_frame, first_error)
        });
        for (index, foot) in feet.iter().enumerate() {
            // Only objects near this frame's footprint can be seen in it.
            let (mut x0, mut x1, mut y0, mut y1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for p in foot {
                x0 = x0.min(p.0);
                x1 = x1.max(p.0);
                y0 = y0.min(p.1);
                y1 = y1.max(p.1);
            }
            let m = 15.0;
            let (objs, original): (Vec<Object>, Vec<usize>) = objects
                .iter()
                .enumerate()
                .filter(|(_, o)| o.x > x0 - m && o.x < x1 + m && o.y > y0 - m && o.y < y1 + m)
                .map(|(i, o)| (*o, i))
                .unzip();
            if job_tx.send((index, objs, original)).is_err() {
                break;
            }
            step(&mut objects, dt, &mut sim_rng);
            if cfg.erratic {
                change_at_random(&mut objects, dt, &mut erratic_rng);
            }
            if cfg.traffic {
                step_traffic(&mut objects, &roads, index as f64 * dt, dt, light_phase);
            }
        }
        drop(job_tx);
        collector.join().expect("collector thread")
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    super::annotations::write_annotations(
        cfg,
        dir,
        &camera,
        &poses,
        (&recurring, &clutter),
        &visible_per_frame,
    )
}

fn write_jpeg(path: &Path, rgb: &[u8], w: u32, h: u32, quality: u8) -> Result<(), IoError> {
    let f = std::fs::File::create(path).map_err(|e| IoError::file(path, e))?;
    let mut bw = std::io::BufWriter::new(f);
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bw, quality);
    image::ImageEncoder::write_image(enc, rgb, w, h, image::ExtendedColorType::Rgb8).map_err(|e| {
        IoError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    })
}
