//! The C ABI driven as C would drive it: bad inputs, pixel layouts, the batched step.

use super::*;
use std::ptr::{null, null_mut};

fn last_error() -> String {
    unsafe { CStr::from_ptr(hv_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn engine() -> *mut HvEngine {
    let mut e = null_mut();
    let st = unsafe { hv_engine_open(c"cpu".as_ptr(), null(), &mut e) };
    assert_eq!(st, HvStatus::HvOk, "{}", last_error());
    e
}

#[test]
fn bad_inputs_are_errors_with_messages_never_crashes() {
    unsafe {
        // Opening.
        assert_eq!(
            hv_engine_open(null(), null(), null_mut()),
            HvStatus::HvErrorNull
        );
        assert!(last_error().contains("out"), "{}", last_error());
        let mut e = null_mut();
        assert_eq!(
            hv_engine_open(c"tpu".as_ptr(), null(), &mut e),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("tpu"));
        let e = engine();
        let mut t = null_mut();
        assert_eq!(
            hv_tracker_new(null(), 64, 48, 30.0, null(), 0, &mut t),
            HvStatus::HvErrorNull
        );
        assert_eq!(
            hv_tracker_new(e, 8, 48, 30.0, null(), 0, &mut t),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("8x48"), "{}", last_error());
        assert_eq!(
            hv_tracker_new(e, 64, 48, f64::NAN, null(), 0, &mut t),
            HvStatus::HvErrorInvalid
        );
        assert_eq!(
            hv_tracker_new(
                e,
                64,
                48,
                30.0,
                c"[track]\nhigh_score = \"high\"".as_ptr(),
                0,
                &mut t
            ),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("config_toml"), "{}", last_error());
        assert!(t.is_null());
        // A settings file by its path: read, and its errors name it.
        let dir = std::env::temp_dir();
        let good = dir.join(format!("homview-capi-good-{}.toml", std::process::id()));
        let bad = dir.join(format!("homview-capi-bad-{}.toml", std::process::id()));
        std::fs::write(&good, "[track]\nhigh_score = 0.7\n").unwrap();
        std::fs::write(&bad, "[track]\nhigh_score = 7.0\n").unwrap();
        let path = |p: &std::path::Path| CString::new(p.to_str().unwrap()).unwrap();
        assert_eq!(
            hv_tracker_new(e, 64, 48, 30.0, path(&bad).as_ptr(), 0, &mut t),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("high_score"), "{}", last_error());
        assert_eq!(
            hv_tracker_new(e, 64, 48, 30.0, path(&good).as_ptr(), 0, &mut t),
            HvStatus::HvOk,
            "{}",
            last_error()
        );
        hv_tracker_free(t);
        t = null_mut();
        let _ = (std::fs::remove_file(&good), std::fs::remove_file(&bad));
        assert_eq!(
            hv_tracker_new(e, 64, 48, 30.0, null(), 0, &mut t),
            HvStatus::HvOk
        );
        assert_eq!(last_error(), "");
        // Stepping.
        let rgb = vec![90u8; 64 * 48 * 3];
        let det = HvDetection {
            left: 10.0,
            top: 10.0,
            width: 12.0,
            height: 9.0,
            score: 0.9,
            class_id: 1,
        };
        let mut n = 0usize;
        assert_eq!(
            hv_tracker_step(
                t,
                null(),
                64 * 3,
                HvPixelFormat::HvRgb as u32,
                &det,
                1,
                &mut n
            ),
            HvStatus::HvErrorNull
        );
        assert_eq!(
            hv_tracker_step(
                t,
                rgb.as_ptr(),
                64 * 3,
                HvPixelFormat::HvRgb as u32,
                null(),
                1,
                &mut n
            ),
            HvStatus::HvErrorNull
        );
        assert_eq!(
            hv_tracker_step(
                t,
                rgb.as_ptr(),
                64 * 2,
                HvPixelFormat::HvRgb as u32,
                &det,
                1,
                &mut n
            ),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("stride 128"), "{}", last_error());
        let nan = HvDetection {
            left: f64::NAN,
            ..det
        };
        assert_eq!(
            hv_tracker_step(
                t,
                rgb.as_ptr(),
                64 * 3,
                HvPixelFormat::HvRgb as u32,
                &nan,
                1,
                &mut n
            ),
            HvStatus::HvErrorInvalid
        );
        assert!(last_error().contains("detection 0"), "{}", last_error());
        let negative = HvDetection { width: -3.0, ..det };
        assert_eq!(
            hv_tracker_step(
                t,
                rgb.as_ptr(),
                64 * 3,
                HvPixelFormat::HvRgb as u32,
                &negative,
                1,
                &mut n
            ),
            HvStatus::HvErrorInvalid
        );
        // Nothing was changed by the failures: the first good step is frame 1.
        let dets = [det, HvDetection { left: 40.0, ..det }];
        assert_eq!(
            hv_tracker_step(
                t,
                rgb.as_ptr(),
                64 * 3,
                HvPixelFormat::HvRgb as u32,
                dets.as_ptr(),
                2,
                &mut n
            ),
            HvStatus::HvOk,
            "{}",
            last_error()
        );
        assert_eq!(n, 2);
        // Reading back: too little room says how much, then the rows by id.
        let mut written = 0usize;
        let mut one = [HvTrack::default(); 1];
        assert_eq!(
            hv_tracker_rows(t, one.as_mut_ptr(), 1, &mut written),
            HvStatus::HvErrorBufferTooSmall
        );
        assert_eq!(written, 2);
        assert_eq!(
            hv_tracker_rows(t, null_mut(), 0, null_mut()),
            HvStatus::HvErrorNull
        );
        let mut rows = [HvTrack::default(); 4];
        assert_eq!(
            hv_tracker_rows(t, rows.as_mut_ptr(), 4, &mut written),
            HvStatus::HvOk
        );
        assert_eq!(written, 2);
        assert_eq!((rows[0].frame, rows[0].id, rows[1].id), (1, 1, 2));
        assert_eq!((rows[0].left, rows[0].class_id), (10.0, 1));
        // Reset starts over; freeing the engine first leaves the tracker working.
        assert_eq!(hv_tracker_reset(t), HvStatus::HvOk);
        hv_engine_free(e);
        let bgra = vec![50u8; 64 * 48 * 4];
        assert_eq!(
            hv_tracker_step(
                t,
                bgra.as_ptr(),
                64 * 4,
                HvPixelFormat::HvRgba as u32,
                dets.as_ptr(),
                2,
                &mut n
            ),
            HvStatus::HvOk
        );
        assert_eq!(
            hv_tracker_rows(t, rows.as_mut_ptr(), 4, &mut written),
            HvStatus::HvOk
        );
        assert_eq!(
            (rows[0].frame, rows[0].id),
            (1, 1),
            "reset restarts frames and ids"
        );
        assert_eq!(
            hv_tracker_step(
                null_mut(),
                null(),
                0,
                HvPixelFormat::HvBgr as u32,
                null(),
                0,
                null_mut()
            ),
            HvStatus::HvErrorNull
        );
        hv_tracker_free(t);
        hv_tracker_free(null_mut());
        hv_engine_free(null_mut());
    }
}

#[test]
fn a_batched_step_gives_each_tracker_the_rows_it_gives_alone() {
    unsafe {
        let e = engine();
        assert_eq!(hv_engine_batch_streams(e, 2, 200), HvStatus::HvOk);
        let (w, h) = (96usize, 64usize);
        let frame = |k: usize| -> Vec<u8> {
            (0..w * h * 3)
                .map(|i| ((i * 31 + k * 7) % 253) as u8)
                .collect()
        };
        let dets = |k: usize, shift: f64| -> Vec<HvDetection> {
            (0..3)
                .map(|j| HvDetection {
                    left: 5.0 + 25.0 * j as f64 + shift * k as f64,
                    top: 10.0 + 12.0 * j as f64,
                    width: 14.0,
                    height: 10.0,
                    score: 0.9,
                    class_id: j,
                })
                .collect()
        };
        let rows_of = |t: *mut HvTracker| -> Vec<(u32, u32, f64, f64)> {
            let mut buf = [HvTrack::default(); 16];
            let mut n = 0;
            assert_eq!(
                hv_tracker_rows(t, buf.as_mut_ptr(), 16, &mut n),
                HvStatus::HvOk
            );
            buf[..n]
                .iter()
                .map(|r| (r.frame, r.id, r.left, r.top))
                .collect()
        };
        let new = || {
            let mut t = null_mut();
            assert_eq!(
                hv_tracker_new(e, w as u32, h as u32, 30.0, null(), 0, &mut t),
                HvStatus::HvOk
            );
            t
        };
        let (a, b, a1, b1) = (new(), new(), new(), new());
        let (mut batched, mut alone) = (Vec::new(), Vec::new());
        for k in 0..12 {
            let (fa, fb) = (frame(k), frame(k + 50));
            let (da, db) = (dets(k, 1.0), dets(k, -0.5));
            let item = |t, f: &Vec<u8>, d: &Vec<HvDetection>| HvStepItem {
                tracker: t,
                pixels: f.as_ptr(),
                stride: w * 3,
                format: HvPixelFormat::HvRgb as u32,
                detections: d.as_ptr(),
                count: d.len(),
                decided: 0,
                status: HvStatus::HvErrorInternal,
            };
            let mut items = [item(a, &fa, &da), item(b, &fb, &db)];
            assert_eq!(
                hv_trackers_step(items.as_mut_ptr(), 2),
                HvStatus::HvOk,
                "{}",
                last_error()
            );
            assert!(items
                .iter()
                .all(|i| i.status == HvStatus::HvOk && i.decided == 3));
            batched.push((rows_of(a), rows_of(b)));
            let mut n = 0;
            assert_eq!(
                hv_tracker_step(
                    a1,
                    fa.as_ptr(),
                    w * 3,
                    HvPixelFormat::HvRgb as u32,
                    da.as_ptr(),
                    3,
                    &mut n
                ),
                HvStatus::HvOk
            );
            assert_eq!(
                hv_tracker_step(
                    b1,
                    fb.as_ptr(),
                    w * 3,
                    HvPixelFormat::HvRgb as u32,
                    db.as_ptr(),
                    3,
                    &mut n
                ),
                HvStatus::HvOk
            );
            alone.push((rows_of(a1), rows_of(b1)));
        }
        assert_eq!(batched, alone);
        // A tracker twice in one batch, and a bad item: errors, the good item still steps.
        let f = frame(0);
        let d = dets(0, 0.0);
        let item = |t, f: &Vec<u8>, d: &Vec<HvDetection>, stride| HvStepItem {
            tracker: t,
            pixels: f.as_ptr(),
            stride,
            format: HvPixelFormat::HvRgb as u32,
            detections: d.as_ptr(),
            count: d.len(),
            decided: 0,
            status: HvStatus::HvOk,
        };
        let mut twice = [item(a, &f, &d, w * 3), item(a, &f, &d, w * 3)];
        assert_eq!(
            hv_trackers_step(twice.as_mut_ptr(), 2),
            HvStatus::HvErrorInvalid
        );
        let mut mixed = [item(a, &f, &d, w * 3), item(b, &f, &d, 1)];
        assert_eq!(
            hv_trackers_step(mixed.as_mut_ptr(), 2),
            HvStatus::HvErrorInvalid
        );
        assert_eq!(
            (mixed[0].status, mixed[1].status),
            (HvStatus::HvOk, HvStatus::HvErrorInvalid)
        );
        assert!(last_error().contains("stride 1"), "{}", last_error());
        assert_eq!(hv_trackers_step(null_mut(), 0), HvStatus::HvErrorNull);
        for t in [a, b, a1, b1] {
            hv_tracker_free(t);
        }
        hv_engine_free(e);
    }
}

#[test]
fn rgb_bgr_and_rgba_with_padded_rows_become_the_same_frame() {
    let (w, h) = (40usize, 30usize);
    let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect();
    let stride = w * 3 + 8;
    let (mut bgr, mut rgba_in) = (vec![0u8; stride * h], vec![0u8; w * 4 * h]);
    for y in 0..h {
        for x in 0..w {
            let p = &rgb[(y * w + x) * 3..][..3];
            bgr[y * stride + x * 3..][..3].copy_from_slice(&[p[2], p[1], p[0]]);
            rgba_in[(y * w + x) * 4..][..4].copy_from_slice(&[p[0], p[1], p[2], 7]);
        }
    }
    let want: Vec<u32> = rgb
        .chunks_exact(3)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 255]))
        .collect();
    assert_eq!(to_packed(&rgb, w * 3, HvPixelFormat::HvRgb, (w, h)), want);
    assert_eq!(to_packed(&bgr, stride, HvPixelFormat::HvBgr, (w, h)), want);
    assert_eq!(
        to_packed(&rgba_in, w * 4, HvPixelFormat::HvRgba, (w, h)),
        want
    );
}

/// Issue 41, items 14-17: an absurd stride, an unknown pixel format, NULL trackers in a batch
/// and a missing settings file are errors that name the argument.
#[test]
fn absurd_arguments_are_invalid_and_named() {
    unsafe {
        let e = engine();
        let mut t = null_mut();
        // Item 17: one line that is a path of a file that is not there.
        assert_eq!(
            hv_tracker_new(e, 64, 48, 30.0, c"/no/such/best.toml".as_ptr(), 0, &mut t),
            HvStatus::HvErrorInvalid
        );
        assert!(
            last_error().contains("/no/such/best.toml: no such settings file"),
            "{}",
            last_error()
        );
        assert_eq!(
            hv_tracker_new(e, 64, 48, 30.0, null(), 0, &mut t),
            HvStatus::HvOk
        );
        let rgb = vec![90u8; 64 * 48 * 3];
        let mut n = 0usize;
        // Item 14: a stride whose rows overflow.
        let st = hv_tracker_step(t, rgb.as_ptr(), usize::MAX, 0, null(), 0, &mut n);
        assert_eq!(st, HvStatus::HvErrorInvalid, "{}", last_error());
        assert!(
            last_error().contains(&format!("stride {}", usize::MAX)),
            "{}",
            last_error()
        );
        // Item 15: a format number outside the enum.
        let st = hv_tracker_step(t, rgb.as_ptr(), 64 * 3, 7, null(), 0, &mut n);
        assert_eq!(st, HvStatus::HvErrorInvalid);
        assert!(last_error().contains("pixel format 7"), "{}", last_error());
        // The tracker is unharmed: the same frame steps.
        let st = hv_tracker_step(t, rgb.as_ptr(), 64 * 3, 0, null(), 0, &mut n);
        assert_eq!(st, HvStatus::HvOk, "{}", last_error());
        // Item 16: NULL trackers in a batch are named as such.
        let item = || HvStepItem {
            tracker: null_mut(),
            pixels: rgb.as_ptr(),
            stride: 64 * 3,
            format: 0,
            detections: null(),
            count: 0,
            decided: 0,
            status: HvStatus::HvErrorInternal,
        };
        let mut items = [item(), item()];
        assert_eq!(
            hv_trackers_step(items.as_mut_ptr(), 2),
            HvStatus::HvErrorNull
        );
        assert!(
            last_error().contains("items[0].tracker is a null pointer"),
            "{}",
            last_error()
        );
        hv_tracker_free(t);
        hv_engine_free(e);
    }
}

/// Detections without frames (issue 46): a tracker from `hv_tracker_new_frameless` is stepped
/// with null pixels and gives the rows of the library's frameless live tracker on the same
/// boxes (a pan: every box moves 3 px a frame); a tracker that looks at the pixels refuses
/// null pixels, naming the frameless one.
#[test]
fn a_frameless_tracker_takes_null_pixels_and_gives_the_librarys_rows() {
    unsafe {
        let e = engine();
        let (w, h) = (320usize, 180usize);
        let boxes = |k: usize| -> Vec<HvDetection> {
            (0..12)
                .map(|j| HvDetection {
                    left: 20.0 + 24.0 * (j % 6) as f64 + 3.0 * k as f64,
                    top: 30.0 + 60.0 * (j / 6) as f64 + 0.5 * (j % 3) as f64,
                    width: 14.0 + (j % 4) as f64,
                    height: 10.0 + (j % 3) as f64,
                    score: 0.9,
                    class_id: 1,
                })
                .collect()
        };
        let mut t = null_mut();
        assert_eq!(
            hv_tracker_new_frameless(e, w as u32, h as u32, 30.0, null(), 0, &mut t),
            HvStatus::HvOk,
            "{}",
            last_error()
        );
        let opts = TrackOptions {
            frameless: true,
            ..TrackOptions::from_config(&homview_core::Config::default(), Some(30.0))
        };
        let compute = (*e).compute.clone();
        let mut library = Tracker::with_options(&compute, &opts, w, h);
        let mut rows = 0;
        for k in 0..20 {
            let d = boxes(k);
            let mut n = 0;
            assert_eq!(
                hv_tracker_step(t, null(), 0, 0, d.as_ptr(), d.len(), &mut n),
                HvStatus::HvOk,
                "{}",
                last_error()
            );
            let dets: Vec<Detection> = d.iter().map(detection_of).collect();
            library.step(&[], &dets).unwrap();
            let mut expected = library.delayed().to_vec();
            expected.sort_by_key(|r| r.id);
            let mut buf = [HvTrack::default(); 32];
            let mut got = 0;
            assert_eq!(
                hv_tracker_rows(t, buf.as_mut_ptr(), 32, &mut got),
                HvStatus::HvOk
            );
            assert_eq!(got, expected.len());
            for (c, r) in buf[..got].iter().zip(&expected) {
                assert_eq!((c.frame, c.id), (r.frame, r.id));
                assert_eq!((c.left, c.top), (r.bbox.left, r.bbox.top));
            }
            rows += got;
        }
        assert!(rows >= 12 * 18, "{rows} rows: the boxes were not tracked");
        // A tracker that looks at the pixels: null pixels are an error that names the way out.
        let mut p = null_mut();
        assert_eq!(
            hv_tracker_new(e, w as u32, h as u32, 30.0, null(), 0, &mut p),
            HvStatus::HvOk
        );
        let d = boxes(0);
        assert_eq!(
            hv_tracker_step(p, null(), 0, 0, d.as_ptr(), d.len(), null_mut()),
            HvStatus::HvErrorNull
        );
        assert!(
            last_error().contains("hv_tracker_new_frameless"),
            "{}",
            last_error()
        );
        hv_tracker_free(t);
        hv_tracker_free(p);
        hv_engine_free(e);
    }
}
