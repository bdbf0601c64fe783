//! What `homview synth` is asked for ([`SynthConfig`]) and what it wrote ([`SynthSummary`]).

use std::path::PathBuf;

use super::camera::{Camera, Pose};
use super::flight::Preset;

/// What `homview synth` makes.
#[derive(Clone, Debug)]
pub struct SynthConfig {
    /// The camera flight.
    pub preset: Preset,
    /// Seed of every random draw (the same seed gives the same sequence).
    pub seed: u64,
    /// Number of frames.
    pub frames: usize,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub fps: f64,
    /// Horizontal field of view of the camera, degrees.
    pub hfov_deg: f64,
    /// JPEG quality of the frames.
    pub jpeg_quality: u8,
    /// Hard conditions: exposure changes, motion blur from camera motion, heavy JPEG
    /// compression (quality 35). The name gets a `-hard` suffix.
    pub degrade: bool,
    /// Objects per frame to aim for (default: a seeded draw between 45 and 100).
    pub density: Option<f64>,
    /// Replace an existing folder of the same name even when `homview synth` did not make it.
    pub force: bool,
    /// A harder detector: misses correlated in time (occlusion runs, mean about 8 frames) and
    /// more jitter on small boxes. The name gets an `-occl` suffix.
    pub hard_detector: bool,
    /// The traffic scene instead of the default one: two lanes per direction with queues at
    /// traffic lights (stop and go), overtaking, speeds up to 15 m/s, similar colours, groups
    /// of pedestrians crossing each other, and trees whose crowns hide what passes under them.
    /// The name gets a `-traffic` suffix.
    pub traffic: bool,
    /// The crowd scene instead of the default one: small static objects (square, packed as close as
    /// the density needs: about 15 px at 2,000 per frame at 1280x720) packed at `density` per frame, every one detected in every frame it is seen, no
    /// false alarms — a parking lot or a crowd seen from a drone. The name gets a `-crowd`
    /// suffix.
    pub crowd: bool,
    /// With `crowd`: the objects move on the ground (each lattice row walks at its own speed,
    /// 0.8 to 1.6 m/s, rows in alternate directions, so neighbours never touch) — a crowd
    /// flowing along a street. The name gets `-crowd-moving`.
    pub crowd_moving: bool,
    /// Buildings on the blocks between the roads (6 to 20 m tall): their roofs and walls move
    /// with parallax, and they hide what passes behind them. The name gets a `-bldg` suffix.
    pub buildings: bool,
    /// Buildings 10 to 25 m tall instead of 6 to 20 m (with `buildings`). The name gets a
    /// `-tall` suffix.
    pub tall: bool,
    /// Every block built and nearly filled (with `buildings`): a town centre whose streets are
    /// the only ground in view. The name gets a `-dense` suffix.
    pub dense_buildings: bool,
    /// The flight's altitude scaled by this factor (1: as scripted, 45 to 100 m; 0.5: a low
    /// flight, where buildings show strong parallax). The name gets `-alt<F>` unless 1.
    pub altitude: f64,
    /// The flight's speed scaled by this factor (the scripted motion played faster or slower;
    /// objects keep their speed). The name gets `-spd<F>` unless 1.
    pub speed: f64,
    /// The share of the detector's jitter variance that is a per-object bias drifting slowly
    /// (AR(1), rho [`crate::synth::detector::BIAS_RHO`]) instead of per-frame noise (0: white
    /// noise). The name gets `-bias<F>` unless 0.
    pub det_bias: f64,
    /// A weak detector, as real ones are (OpenCV's HOG, SSDLite on tiles): recall falling with
    /// size and occlusion to about half, loose boxes (too tall and too wide), duplicates (a
    /// part beside the whole), false boxes that persist on static clutter and move with the
    /// ground beside random ones, and scores of true and false boxes overlapping (see
    /// [`crate::synth::detector::detect_weak`]). Misses come in occlusion runs as with
    /// `hard_detector`. The name gets a `-weak` suffix.
    pub weak_detector: bool,
    /// With `weak_detector`: how its scores rank its boxes (flat: true and false overlapping
    /// throughout; ranked: its confident boxes mostly true, a long tail of low-scored false
    /// ones, as SSDLite on tiles). The name gets `-weak` or `-weakr`.
    pub weak_scores: WeakScores,
    /// With `weak_detector`: its errors persist over about this many frames (see
    /// [`crate::synth::detector::Persistent`]): whether an object is found, its duplicates,
    /// its looseness, jitter and score, and a clutter place's firing drift instead of being drawn
    /// afresh every frame, as a real detector, a function of nearly the same picture from one
    /// frame to the next, repeats itself; each frame's chances unchanged. 0 draws every frame
    /// afresh. The name gets `-persist<F>` unless 0.
    pub weak_persist: f64,
    /// With `weak_detector`: the spread of a found object's box errors (how much larger than
    /// the object its box is, and its jitter) times this; 1 is the weak detector's own (mean
    /// IoU of a hit about 0.70), 2.5 about 0.63 with near a third of its false boxes near a
    /// true object, as a real detector's loose boxes (issue 42: 0.67-0.71, 25-65%). The name
    /// gets `-loose<K>` unless 1.
    pub weak_loose: f64,
    /// With `weak_detector`: the share of found objects that also get a shifted copy, a box of
    /// about their size moved a quarter to a half of it sideways or up or down (a tile seam or a
    /// sliding window's neighbour that NMS kept: IoU 0.3-0.6 with the object, not nested in it,
    /// so duplicate rules that look for nested boxes miss it), scored 0.6-1.05 of the object's
    /// own (sometimes above it). 0 makes none. The name gets `-shift<P>` unless 0.
    pub weak_shifted: f64,
    /// Objects that change their motion at random moments, as people milling about a square
    /// and cars in stop-and-go: about once a second a walker takes a new heading and a speed
    /// of 0-2 m/s and a driver a new speed to aim for of 0-13 m/s, so a constant velocity
    /// carried over a gap often misses. The name gets `-erratic`.
    pub erratic: bool,
    /// What the ground looks like: the photographs, or snow, water or night, where the image
    /// says little to the camera stage. The name gets `-snow`, `-water` or `-night`.
    pub ground: super::texture::Ground,
}

impl SynthConfig {
    /// Settings for one sequence, everything else at its default.
    pub fn new(preset: Preset, seed: u64, frames: usize, width: u32, height: u32) -> Self {
        Self {
            preset,
            seed,
            frames,
            width,
            height,
            fps: 30.0,
            hfov_deg: 60.0,
            jpeg_quality: 90,
            degrade: false,
            density: None,
            force: false,
            hard_detector: false,
            crowd: false,
            crowd_moving: false,
            traffic: false,
            buildings: false,
            tall: false,
            dense_buildings: false,
            altitude: 1.0,
            speed: 1.0,
            det_bias: 0.0,
            weak_detector: false,
            weak_scores: WeakScores::Flat,
            weak_persist: 0.0,
            weak_loose: 1.0,
            weak_shifted: 0.0,
            erratic: false,
            ground: super::texture::Ground::Photo,
        }
    }

    /// The buildings' (lowest, tallest) heights, metres.
    pub fn building_heights(&self) -> (f64, f64) {
        if self.tall {
            (10.0, 25.0)
        } else {
            (6.0, 20.0)
        }
    }

    /// Folder name of the sequence: `<preset>-s<seed>`.
    pub fn name(&self) -> String {
        let suffix = if self.degrade { "-hard" } else { "" };
        let occl = match (self.hard_detector, self.weak_detector) {
            (_, true) if self.weak_scores == WeakScores::Ranked => "-weakr",
            (_, true) => "-weak",
            (true, false) => "-occl",
            (false, false) => "",
        };
        let traffic = if self.traffic { "-traffic" } else { "" };
        let crowd = match (self.crowd, self.crowd_moving) {
            (false, _) => "",
            (true, false) => "-crowd",
            (true, true) => "-crowd-moving",
        };
        let bldg = if self.buildings { "-bldg" } else { "" };
        let tall = match (self.tall, self.dense_buildings) {
            (false, false) => "",
            (true, false) => "-tall",
            (false, true) => "-dense",
            (true, true) => "-tall-dense",
        };
        let factor = |tag: &str, f: f64| {
            if f == 1.0 {
                String::new()
            } else {
                format!("-{tag}{f}")
            }
        };
        let (alt, spd) = (factor("alt", self.altitude), factor("spd", self.speed));
        let bias = if self.det_bias == 0.0 {
            String::new()
        } else {
            format!("-bias{}", self.det_bias)
        };
        let persist = if self.weak_persist == 0.0 {
            String::new()
        } else {
            format!("-persist{}", self.weak_persist)
        };
        let persist = if self.weak_loose == 1.0 {
            persist
        } else {
            format!("{persist}-loose{}", self.weak_loose)
        };
        let shifted = if self.weak_shifted == 0.0 {
            String::new()
        } else {
            format!("-shift{}", self.weak_shifted)
        };
        let erratic = if self.erratic { "-erratic" } else { "" };
        format!(
            "{}-s{}{traffic}{crowd}{bldg}{tall}{alt}{spd}{suffix}{occl}{persist}{shifted}{erratic}{bias}{}",
            self.preset.name(),
            self.seed,
            self.ground.suffix()
        )
    }
}

/// What was written.
#[derive(Clone, Debug)]
pub struct SynthSummary {
    /// The sequence folder.
    pub dir: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// Ground-truth lines.
    pub gt_rows: usize,
    /// Detection lines.
    pub det_rows: usize,
    /// Distinct ground-truth identities.
    pub ids: usize,
    /// Fewest objects in a frame.
    pub min_objects: usize,
    /// Most objects in a frame.
    pub max_objects: usize,
    /// Camera poses and the ground-to-image homography of every frame (for tests and tools).
    pub poses: Vec<Pose>,
    /// The camera intrinsics.
    pub camera: Camera,
}

/// How a weak detector's scores rank its boxes ([`SynthConfig::weak_scores`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum WeakScores {
    /// True and false boxes scored alike from low to high (true 0.66 on average, false 0.46):
    /// a score threshold keeps or loses both.
    #[default]
    Flat,
    /// More boxes, most of the false ones scored low: its confident boxes are mostly true
    /// (after SSDLite on tiles: recall / precision about 0.49 / 0.20 at a score of 0.1, 0.34 /
    /// 0.52 at 0.5, 0.26 / 0.65 at 0.7); an object it sees is seen confidently or weakly
    /// throughout.
    Ranked,
}
