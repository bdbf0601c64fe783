//! How every entry point builds its [`TrackOptions`] from the settings ([`Config`]): one
//! constructor, with the frame-rate scaling of the settings given in seconds.

use crate::config::Config;
use crate::track::TrackOptions;

impl TrackOptions {
    /// The options from the settings (`[track]`, `[fhe]` with its tables, `[link]`), for a
    /// stream at `fps` frames per second when known: the buffers given in seconds become frames
    /// (`None` leaves that to [`TrackOptions::for_frame_rate`], which the file
    /// path calls with each sequence's rate). No embeddings, FHE on, no latency.
    pub fn from_config(config: &Config, fps: Option<f32>) -> Self {
        let opts = Self {
            tracker: config.track.clone(),
            fhe: config.fhe_config(),
            link: config.link.clone(),
            ..Self::default()
        };
        match fps {
            Some(f) => opts.for_frame_rate(f),
            None => opts,
        }
    }

    /// The same options for a stream at `fps` frames per second (the settings given in seconds
    /// become frames).
    pub fn for_frame_rate(&self, fps: f32) -> Self {
        Self {
            tracker: self.tracker.for_frame_rate(fps),
            ..self.clone()
        }
    }
}
