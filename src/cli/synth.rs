//! `homview synth`: one synthetic moving-camera sequence with exact ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use homview::synth::{self, Preset, SynthConfig};

#[derive(clap::Args)]
pub struct Args {
    #[arg(long, value_enum)]
    preset: Preset,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Frame size, WxH.
    #[arg(long, default_value = "1280x720", value_parser = super::parse_size)]
    size: (u32, u32),
    /// Output root; the sequence goes to OUT/<preset>-s<seed>/.
    #[arg(long)]
    out: PathBuf,
    /// Hard conditions: exposure changes, motion blur, heavy JPEG compression
    /// (the sequence is named <preset>-s<seed>-hard).
    #[arg(long)]
    degrade: bool,
    /// Replace an existing folder of that name even if `homview synth` did not make it.
    #[arg(long)]
    force: bool,
    /// A harder detector: misses correlated in time (occlusion runs) and more jitter on small
    /// boxes (the sequence is named <preset>-s<seed>-occl).
    #[arg(long)]
    hard_detector: bool,
    /// A weak detector as real ones are: about half the objects found (fewer small or
    /// occluded ones), loose boxes, duplicates, false boxes repeated on static clutter, scores
    /// of true and false boxes overlapping (the sequence is named <preset>-s<seed>-weak).
    #[arg(long, conflicts_with = "hard_detector")]
    weak_detector: bool,
    /// With --weak-detector: flat (true and false boxes scored alike) or ranked (its confident
    /// boxes mostly true, many low-scored false ones, as SSDLite on tiles; the name gets
    /// -weakr instead of -weak).
    #[arg(long, value_enum, default_value_t = homview::synth::WeakScores::Flat, requires = "weak_detector")]
    weak_scores: homview::synth::WeakScores,
    /// With --weak-detector: its errors persist over about FRAMES frames (whether an object
    /// is found, its duplicates, looseness, jitter and score, a clutter place's firing), as a
    /// real detector repeats itself on nearly the same picture; each frame's chances unchanged;
    /// 0 draws every frame afresh (the name gets -persist<FRAMES> unless 0).
    #[arg(long, default_value_t = 0.0, requires = "weak_detector", value_name = "FRAMES", value_parser = parse_frames)]
    weak_persist: f64,
    /// With --weak-detector: the spread of a found object's box errors (looseness and jitter)
    /// times K: 2.5 gives a walking street's people a mean IoU of a hit about 0.63 and near a
    /// third of the false boxes near a true object, as real detectors' loose boxes (the name
    /// gets -loose<K> unless 1).
    #[arg(long, default_value_t = 1.0, requires = "weak_detector", value_name = "K", value_parser = parse_factor)]
    weak_loose: f64,
    /// With --weak-detector: the share P of found objects that also get a shifted copy (a box
    /// of their size moved a quarter to a half of it sideways or up or down, as a tile seam or
    /// a sliding window's neighbour gives: near the object, not nested in it), scored 0.6-1.05
    /// of the object's; 0 makes none (the name gets -shift<P> unless 0).
    #[arg(long, default_value_t = 0.0, requires = "weak_detector", value_name = "P", value_parser = parse_share)]
    weak_shifted: f64,
    /// Objects that change their motion at random moments: about once a second a walker takes
    /// a new heading and a speed of 0-2 m/s, a driver a new speed of 0-13 m/s (people milling
    /// about, stop-and-go), so coasting and filling across gaps often miss (the name gets
    /// -erratic).
    #[arg(long)]
    erratic: bool,
    /// The traffic scene: two lanes per direction with queues at traffic lights, overtaking,
    /// speeds up to 15 m/s, similar colours, pedestrian groups crossing each other, trees
    /// hiding what passes under them (the sequence is named <preset>-s<seed>-traffic).
    #[arg(long)]
    traffic: bool,
    /// The crowd scene: small static objects packed at --density per frame, every one
    /// detected every frame (the sequence is named <preset>-s<seed>-crowd).
    #[arg(long, requires = "density", conflicts_with = "traffic")]
    crowd: bool,
    /// With --crowd: the objects move (each lattice row walks at its own speed, rows in
    /// alternate directions; the sequence is named <preset>-s<seed>-crowd-moving).
    #[arg(long, requires = "crowd")]
    moving: bool,
    /// Buildings on the blocks between the roads, 6 to 20 m tall: parallax, and objects
    /// hidden behind them (the sequence is named <preset>-s<seed>-bldg...).
    #[arg(long, conflicts_with = "crowd")]
    buildings: bool,
    /// With --buildings: buildings 10 to 25 m tall (the name gets -tall).
    #[arg(long, requires = "buildings")]
    tall: bool,
    /// With --buildings: every block built and nearly filled, a town centre whose streets are
    /// the only ground in view (the name gets -dense).
    #[arg(long, requires = "buildings")]
    dense_buildings: bool,
    /// The flight's altitude scaled by F (0.5: a low flight with strong parallax; never below
    /// 8 m over the tallest roof). The name gets -alt<F>.
    #[arg(long, default_value_t = 1.0, value_parser = parse_factor)]
    altitude: f64,
    /// The flight's speed scaled by F (2: the scripted camera motion twice as fast; objects
    /// keep their speed). The name gets -spd<F>.
    #[arg(long, default_value_t = 1.0, value_parser = parse_factor)]
    speed: f64,
    /// Detector noise that is not white: this share (0 to 1) of the jitter's variance is a
    /// per-object bias drifting slowly (AR(1), rho 0.95: a box that stays too tall for many
    /// frames), the rest per-frame noise; the size of the errors stays the same. The name gets
    /// -bias<F>.
    #[arg(long, default_value_t = 0.0, value_parser = parse_share)]
    det_bias: f64,
    /// Objects per frame to aim for (default: a seeded draw between 45 and 100).
    #[arg(long)]
    density: Option<f64>,
    /// What the ground looks like: photo (aerial photographs with roads), or where the image
    /// says little to the camera stage: snow (nearly uniform), water (ripples new every
    /// frame), night (dark, heavy sensor noise). The name gets -snow, -water or -night.
    #[arg(long, value_enum, default_value_t = homview::synth::Ground::Photo)]
    ground: homview::synth::Ground,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let mut cfg = SynthConfig::new(a.preset, a.seed, a.frames, a.size.0, a.size.1);
    cfg.degrade = a.degrade;
    cfg.force = a.force;
    cfg.density = a.density;
    cfg.hard_detector = a.hard_detector;
    cfg.weak_detector = a.weak_detector;
    cfg.weak_scores = a.weak_scores;
    cfg.weak_persist = a.weak_persist;
    cfg.weak_loose = a.weak_loose;
    cfg.weak_shifted = a.weak_shifted;
    cfg.erratic = a.erratic;
    cfg.traffic = a.traffic;
    cfg.crowd = a.crowd;
    cfg.crowd_moving = a.moving;
    cfg.buildings = a.buildings;
    cfg.tall = a.tall;
    cfg.dense_buildings = a.dense_buildings;
    cfg.altitude = a.altitude;
    cfg.speed = a.speed;
    cfg.det_bias = a.det_bias;
    cfg.ground = a.ground;
    let bar = super::progress_bar(cfg.frames, format!("synth {}", cfg.name()));
    let s = synth::generate_with_progress(&cfg, &a.out, &|done, _| bar.set_position(done as u64))
        .with_context(|| format!("writing {}", a.out.join(cfg.name()).display()))?;
    bar.finish_and_clear();
    println!(
        "wrote {}: {} frames {}x{}, {} ground-truth boxes ({} ids, {}..{} per frame), {} detections",
        s.dir.display(),
        s.frames,
        a.size.0,
        a.size.1,
        s.gt_rows,
        s.ids,
        s.min_objects,
        s.max_objects,
        s.det_rows
    );
    Ok(ExitCode::SUCCESS)
}

/// A share between 0 and 1.
fn parse_share(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a number from 0 to 1")),
    }
}

/// A number of frames from 0 to 1000 (fractions allowed).
fn parse_frames(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1000.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a number of frames from 0 to 1000")),
    }
}

/// A scale factor between 0.1 and 10.
fn parse_factor(s: &str) -> Result<f64, String> {
    let f: f64 = s
        .parse()
        .map_err(|_| format!("expected a number such as 0.5, got {s:?}"))?;
    if (0.1..=10.0).contains(&f) {
        Ok(f)
    } else {
        Err(format!("expected a factor from 0.1 to 10, got {f}"))
    }
}
