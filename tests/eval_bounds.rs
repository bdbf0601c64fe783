//! An evaluation too large for TrackEval's dense tables is refused with a clear error instead of
//! exhausting memory (a crowd of 25,000 objects per frame was killed by the system).

use homview::detection::TrackRow;
use homview::eval::{evaluate_sequence, Protocol};
use homview::geometry::BoxLTWH;
use homview::io::mot::GtBox;

fn boxes(n: u32) -> (Vec<GtBox>, Vec<TrackRow>) {
    let bbox = |k: u32| BoxLTWH {
        left: (k % 200) as f64 * 6.0,
        top: (k / 200) as f64 * 6.0,
        width: 5.0,
        height: 5.0,
    };
    let gt = (0..n)
        .map(|k| GtBox {
            frame: 1,
            id: k + 1,
            bbox: bbox(k),
            flag: 1,
            class: 1,
            visibility: 1.0,
        })
        .collect();
    let res = (0..n)
        .map(|k| TrackRow {
            frame: 1,
            id: k + 1,
            bbox: bbox(k),
            score: 1.0,
            class: 1,
        })
        .collect();
    (gt, res)
}

#[test]
fn an_evaluation_past_the_dense_bounds_is_an_error_not_an_abort() {
    // 16,500 x 16,500 boxes in one frame: 272 million pairs, past 2^28.
    let (gt, res) = boxes(16_500);
    let err = match evaluate_sequence("crowd", &gt, &res, 1, Protocol::Default) {
        Ok(_) => panic!("a 16,500 x 16,500 frame was evaluated densely"),
        Err(e) => e.message,
    };
    assert!(
        err.contains("crowd") && err.contains("16500 ground-truth ids"),
        "{err}"
    );
    assert!(err.contains("beyond what the dense evaluation"), "{err}");
}

#[test]
fn an_evaluation_within_the_bounds_still_scores() {
    let (gt, res) = boxes(2_000);
    let r = evaluate_sequence("small", &gt, &res, 1, Protocol::Default).unwrap();
    let m = r.stats.summary();
    assert!(
        (m.mota - 1.0).abs() < 1e-12 && (m.idf1 - 1.0).abs() < 1e-12,
        "{m:?}"
    );
}
