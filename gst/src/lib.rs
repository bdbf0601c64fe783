//! `libgsthomview.so`: HomView as a GStreamer plugin. Its one element, `homviewtrack`
//! ([`track`]), passes video frames through unchanged and tracks the objects on them: detections
//! come from each buffer's `GstVideoRegionOfInterestMeta` (as DL Streamer's detectors attach
//! them) or from a detections file; tracks go out as the same metas carrying the track id in an
//! `object_id` structure (as `gvatrack` writes it), as an element message per frame, and, when
//! asked, as a MOTChallenge results file.
//!
//! Layout: [`track`] (the element: properties, caps, events), [`frame`] (a mapped video frame
//! to the tracker's packed RGBA), [`rois`] (region-of-interest metas to detections and tracks
//! back), [`draw`] (tracks drawn onto frames by the command line's renderer).

pub mod draw;
pub mod frame;
pub mod rois;
pub mod track;

use gst::glib;

fn plugin_init(plugin: &gst::Plugin) -> Result<(), glib::BoolError> {
    track::register(plugin)
}

// The macro's items (the plugin descriptor, `plugin_register_static`) carry no documentation
// of their own.
#[allow(missing_docs)]
mod plugin {
    use super::plugin_init;
    gst::plugin_define!(
        homview,
        env!("CARGO_PKG_DESCRIPTION"),
        plugin_init,
        env!("CARGO_PKG_VERSION"),
        "MIT/X11",
        "gst-homview",
        "gst-homview",
        env!("CARGO_PKG_REPOSITORY"),
        "2026-12-23"
    );
}
pub use plugin::plugin_register_static;
