//! The track lifecycle, frame by frame on hand-made detections (CPU twins, no appearance):
//! first-frame tracks, tentative tracks and their confirmation or removal, lost tracks kept in
//! view for `lost_buffer` frames and re-identified, lost tracks out of view kept for
//! `offscreen_buffer` frames, class-aware matching, and frames out of order.

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::track::{TrackState, TrackerConfig, TrackerCore};
use homview::Detection;

fn det(l: f64, t: f64, class: i32) -> Detection {
    Detection {
        frame: 0,
        bbox: BoxLTWH {
            left: l,
            top: t,
            width: 20.0,
            height: 20.0,
        },
        score: 0.9,
        class,
    }
}

fn core(cfg: TrackerConfig) -> TrackerCore {
    let mut c = TrackerCore::new(TrackerConfig { vcil: false, ..cfg });
    c.set_frame_size(200, 200);
    c
}

fn ids(c: &mut TrackerCore, t: usize, h: &Homography, dets: &[Detection]) -> Vec<u32> {
    let mut v: Vec<u32> = c
        .step(&Compute::Cpu, t, h, dets)
        .expect("step")
        .iter()
        .map(|tr| tr.id)
        .collect();
    v.sort();
    v
}

const I: fn() -> Homography = Homography::identity;

#[test]
fn first_frame_tracks_at_once_later_ones_after_a_second_match() {
    let mut c = core(TrackerConfig::default());
    assert_eq!(ids(&mut c, 0, &I(), &[det(10.0, 10.0, 4)]), vec![1]);
    // A new object in frame 1 is tentative: not reported, no identity yet.
    assert_eq!(
        ids(&mut c, 1, &I(), &[det(10.0, 10.0, 4), det(100.0, 100.0, 4)]),
        vec![1]
    );
    let tentative: Vec<_> = c
        .tracks()
        .iter()
        .filter(|t| t.state == TrackState::Tentative)
        .collect();
    assert_eq!(tentative.len(), 1);
    assert_eq!(tentative[0].id, 0);
    // Matched again: confirmed with the next identity.
    assert_eq!(
        ids(&mut c, 2, &I(), &[det(11.0, 10.0, 4), det(101.0, 100.0, 4)]),
        vec![1, 2]
    );
}

#[test]
fn an_unconfirmed_tentative_track_is_removed() {
    let mut c = core(TrackerConfig::default());
    ids(&mut c, 0, &I(), &[det(10.0, 10.0, 4)]);
    ids(&mut c, 1, &I(), &[det(10.0, 10.0, 4), det(100.0, 100.0, 4)]);
    assert_eq!(c.tracks().len(), 2);
    ids(&mut c, 2, &I(), &[det(10.0, 10.0, 4)]);
    assert_eq!(c.tracks().len(), 1, "the tentative track went");
    assert!(c.tracks().iter().all(|t| t.state != TrackState::Removed));
    // The object comes back: a new track, a new identity once confirmed.
    ids(&mut c, 3, &I(), &[det(10.0, 10.0, 4), det(100.0, 100.0, 4)]);
    assert_eq!(
        ids(&mut c, 4, &I(), &[det(10.0, 10.0, 4), det(100.0, 100.0, 4)]),
        vec![1, 2]
    );
}

#[test]
fn a_lost_track_in_view_is_kept_lost_buffer_frames_then_removed() {
    let cfg = TrackerConfig {
        lost_buffer: 3,
        offscreen_buffer: 10,
        ..TrackerConfig::default()
    };
    let mut c = core(cfg.clone());
    ids(&mut c, 0, &I(), &[det(50.0, 50.0, 4)]);
    for t in 1..=3 {
        assert!(
            ids(&mut c, t, &I(), &[]).is_empty(),
            "lost tracks are not reported"
        );
        assert_eq!(c.tracks()[0].state, TrackState::Lost);
        assert_eq!(c.tracks()[0].lost_in_view, t as u32);
    }
    // Re-identified within the buffer: the same identity.
    assert_eq!(ids(&mut c, 4, &I(), &[det(51.0, 50.0, 4)]), vec![1]);
    // Lost again for more than lost_buffer frames in view: removed.
    let mut c = core(cfg);
    ids(&mut c, 0, &I(), &[det(50.0, 50.0, 4)]);
    for t in 1..=3 {
        ids(&mut c, t, &I(), &[]);
        assert_eq!(c.tracks().len(), 1);
    }
    ids(&mut c, 4, &I(), &[]);
    assert!(
        c.tracks().is_empty(),
        "removed after lost_buffer frames in view"
    );
    // A detection there now starts a new (tentative) track.
    assert!(ids(&mut c, 5, &I(), &[det(50.0, 50.0, 4)]).is_empty());
}

#[test]
fn a_lost_track_out_of_view_ages_only_by_the_offscreen_buffer() {
    let cfg = TrackerConfig {
        lost_buffer: 2,
        offscreen_buffer: 8,
        ..TrackerConfig::default()
    };
    let mut c = core(cfg);
    ids(&mut c, 0, &I(), &[det(10.0, 10.0, 4)]);
    // The camera pans 150 px right: the object's box lands at x < 0, out of the 200 px view.
    let pan = Homography::from_row_major(&[1.0, 0.0, -150.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    ids(&mut c, 1, &pan, &[]);
    for t in 2..=8 {
        ids(&mut c, t, &I(), &[]);
        assert_eq!(c.tracks().len(), 1, "frame {t}: kept while out of view");
        assert_eq!(c.tracks()[0].lost_in_view, 0);
    }
    ids(&mut c, 9, &I(), &[]);
    assert!(
        c.tracks().is_empty(),
        "removed after offscreen_buffer frames in all"
    );
    // With offscreen_buffer 0 (ByteTrack's rule) every lost frame counts.
    let mut c = core(TrackerConfig {
        lost_buffer: 2,
        offscreen_buffer: 0,
        ..TrackerConfig::default()
    });
    ids(&mut c, 0, &I(), &[det(10.0, 10.0, 4)]);
    ids(&mut c, 1, &pan, &[]);
    ids(&mut c, 2, &I(), &[]);
    assert_eq!(c.tracks().len(), 1);
    ids(&mut c, 3, &I(), &[]);
    assert!(c.tracks().is_empty());
}

#[test]
fn tracks_match_only_their_own_class_when_class_aware() {
    let mut c = core(TrackerConfig::default());
    ids(&mut c, 0, &I(), &[det(50.0, 50.0, 4)]);
    // The same place, another class: not the car's track; the car's track is lost.
    assert!(ids(&mut c, 1, &I(), &[det(50.0, 50.0, 1)]).is_empty());
    assert_eq!(c.tracks()[0].state, TrackState::Lost);
    let mut c = core(TrackerConfig {
        class_aware: false,
        ..TrackerConfig::default()
    });
    ids(&mut c, 0, &I(), &[det(50.0, 50.0, 4)]);
    assert_eq!(ids(&mut c, 1, &I(), &[det(50.0, 50.0, 1)]), vec![1]);
}

#[test]
fn the_camera_motion_carries_a_track_across_a_pan() {
    let mut c = core(TrackerConfig::default());
    ids(&mut c, 0, &I(), &[det(120.0, 50.0, 4)]);
    // The camera pans 60 px: the object (still on the ground) appears 60 px to the left.
    let pan = Homography::from_row_major(&[1.0, 0.0, -60.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(ids(&mut c, 1, &pan, &[det(60.0, 50.0, 4)]), vec![1]);
    // Without HMF the boxes do not overlap: a new track would be needed.
    let mut c = core(TrackerConfig {
        hmf: false,
        ..TrackerConfig::default()
    });
    ids(&mut c, 0, &I(), &[det(120.0, 50.0, 4)]);
    assert!(ids(&mut c, 1, &pan, &[det(60.0, 50.0, 4)]).is_empty());
}

#[test]
fn frames_out_of_order_are_an_error_not_a_panic() {
    let mut c = core(TrackerConfig::default());
    ids(&mut c, 0, &I(), &[det(50.0, 50.0, 4)]);
    let err = c
        .step(&Compute::Cpu, 5, &I(), &[])
        .expect_err("frame 5 after frame 0");
    assert!(err.to_string().contains("out of order"), "{err}");
}
