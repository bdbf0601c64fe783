//! Putting a [`TrackerCore`] back as it was before a step that failed, so the live tracker's
//! update either succeeds or changes nothing.

use super::core::TrackerCore;
use super::lifecycle::Track;
use crate::fhe::HomographyChain;

/// The state a step changes before it can fail ([`TrackerCore::snapshot`]). The frame's output
/// and detection classes are not in it: a step writes its output only once it cannot fail
/// any more, and the classes are rewritten by every step before they are read.
pub struct CoreSnapshot {
    tracks: Vec<Track>,
    chain: HomographyChain,
    next_id: u32,
    frame: Option<usize>,
    duplicate_rate: super::duplicates::DuplicateRate,
    births: super::calibrate::BirthOutcomes,
    coast_record: super::evidence::HitRecord,
    other_sims: super::appearance_trust::OtherSimilarities,
}

impl TrackerCore {
    /// What the next step may change, to be put back with [`Self::restore`] when it fails.
    pub fn snapshot(&self) -> CoreSnapshot {
        CoreSnapshot {
            tracks: self.tracks.clone(),
            chain: self.chain.clone(),
            next_id: self.next_id,
            frame: self.frame,
            duplicate_rate: self.duplicate_rate.clone(),
            births: self.births.clone(),
            coast_record: self.coast_record.clone(),
            other_sims: self.other_sims.clone(),
        }
    }

    /// Puts back the state of [`Self::snapshot`].
    pub fn restore(&mut self, s: CoreSnapshot) {
        self.tracks = s.tracks;
        self.chain = s.chain;
        self.next_id = s.next_id;
        self.frame = s.frame;
        self.duplicate_rate = s.duplicate_rate;
        self.births = s.births;
        self.coast_record = s.coast_record;
        self.other_sims = s.other_sims;
    }
}
