//! `homviewtrack`: a video filter that passes frames through unchanged and tracks on them
//! (see the crate documentation for what goes in and out). Every `homviewtrack` of one process
//! naming one backend shares one `homview::Engine` (`Engine::shared`): kernels compiled once.

use gst::glib;
use gst::prelude::*;

mod imp;

glib::wrapper! {
    /// The `homviewtrack` element.
    pub struct HomViewTrack(ObjectSubclass<imp::HomViewTrack>)
        @extends gst_base::BaseTransform, gst::Element, gst::Object;
}

/// Registers `homviewtrack` with `plugin`.
pub fn register(plugin: &gst::Plugin) -> Result<(), glib::BoolError> {
    gst::Element::register(
        Some(plugin),
        "homviewtrack",
        gst::Rank::NONE,
        HomViewTrack::static_type(),
    )
}
