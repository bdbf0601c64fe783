//! Several trackers in one call: [`hv_trackers_step`] (the shape of DeepStream's
//! `NvMOT_Process`) and [`hv_engine_batch_streams`] (their frames in shared GPU submissions).

use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::{guarded, null, set_error, step_one, HvDetection, HvEngine, HvStatus, HvTracker};

/// One tracker's frame in a batched step ([`hv_trackers_step`]).
#[repr(C)]
pub struct HvStepItem {
    /// The tracker (each item a different one).
    pub tracker: *mut HvTracker,
    /// Its frame's pixels, as for [`hv_tracker_step`].
    pub pixels: *const u8,
    /// Bytes from one row to the next.
    pub stride: usize,
    /// How the pixels are laid out (an [`HvPixelFormat`]; other numbers are refused).
    pub format: u32,
    /// Its detections.
    pub detections: *const HvDetection,
    /// How many.
    pub count: usize,
    /// Out: how many rows the frame decided.
    pub decided: usize,
    /// Out: this item's status (its message is not kept: step it alone to read one).
    pub status: HvStatus,
}

/// Steps several trackers, one frame each, in one call (the shape of DeepStream's
/// `NvMOT_Process`): the frames are tracked at once on threads of their own, sharing the
/// engine. Each item's `status` and `decided` are written; the call returns `HV_OK` when every
/// item succeeded, else the first failed item's status (and its message in
/// [`hv_last_error`]). The same tracker must not appear twice.
///
/// # Safety
/// `items` points to `n` items, each valid for [`hv_tracker_step`], with distinct trackers.
#[no_mangle]
pub unsafe extern "C" fn hv_trackers_step(items: *mut HvStepItem, n: usize) -> HvStatus {
    if items.is_null() {
        set_error("items is a null pointer");
        return HvStatus::HvErrorNull;
    }
    let items = std::slice::from_raw_parts_mut(items, n);
    if let Some(k) = items.iter().position(|i| i.tracker.is_null()) {
        set_error(&format!("items[{k}].tracker is a null pointer"));
        return HvStatus::HvErrorNull;
    }
    let mut seen: Vec<usize> = items.iter().map(|i| i.tracker as usize).collect();
    seen.sort_unstable();
    if seen.windows(2).any(|w| w[0] == w[1]) {
        set_error("the same tracker appears twice in one batch");
        return HvStatus::HvErrorInvalid;
    }
    // Raw pointers are not Send: each thread gets its item's address.
    let results: Vec<(HvStatus, String)> = std::thread::scope(|s| {
        let handles: Vec<_> = items
            .iter_mut()
            .map(|item| {
                let at = item as *mut HvStepItem as usize;
                s.spawn(move || {
                    let item = &mut *(at as *mut HvStepItem);
                    let mut decided = 0usize;
                    let r = catch_unwind(AssertUnwindSafe(|| {
                        step_one(
                            item.tracker,
                            item.pixels,
                            item.stride,
                            item.format,
                            item.detections,
                            item.count,
                            &mut decided,
                        )
                    }));
                    let (status, message) = match r {
                        Ok(Ok(())) => (HvStatus::HvOk, String::new()),
                        Ok(Err(e)) => e,
                        Err(_) => (HvStatus::HvErrorInternal, "internal error (a panic)".into()),
                    };
                    item.status = status;
                    item.decided = decided;
                    (status, message)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or((HvStatus::HvErrorInternal, "a step thread panicked".into()))
            })
            .collect()
    });
    match results.into_iter().find(|r| r.0 != HvStatus::HvOk) {
        Some((status, message)) => {
            set_error(&message);
            status
        }
        None => {
            set_error("");
            HvStatus::HvOk
        }
    }
}

/// Frames of up to `streams` trackers of this engine stepped on several threads at about the
/// same time go to the device in one submission, each waiting at most `window_us`
/// microseconds for the others (a GPU engine; nothing changes on the CPU twins). The tracks
/// are the same; 1 turns it off.
///
/// # Safety
/// `engine` came from [`hv_engine_open`].
#[no_mangle]
pub unsafe extern "C" fn hv_engine_batch_streams(
    engine: *const HvEngine,
    streams: u32,
    window_us: u32,
) -> HvStatus {
    guarded(|| {
        if engine.is_null() {
            return Err(null("engine"));
        }
        let e = homview_core::Engine::from_compute((*engine).compute.clone());
        e.batch_streams(
            streams as usize,
            std::time::Duration::from_micros(window_us as u64),
        );
        Ok(())
    })
}
