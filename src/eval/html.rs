//! `homview eval --html report.html`: one self-contained page (styles, script and images inline,
//! nothing fetched): the metric table per sequence and combined, bar charts (inline SVG) of
//! HOTA / IDF1 / MOTA per sequence and of the identity-switch classes, and a gallery of identity
//! switches — for each (the first 100, worst sequences first) a strip of crops of the object
//! from frames before and after the switch, with the two ids and the class — built from the
//! sequence's frames when they are there (`<seq>/img1/*.jpg`).

use std::fmt::Write as _;

use image::ImageEncoder as _;
use std::path::Path;

use super::clear::Switch;
use super::report::EvalReport;
use super::Summary;
use crate::geometry::BoxLTWH;

/// Switches shown in the gallery at most.
pub const GALLERY_LIMIT: usize = 100;

/// Frames of each strip, relative to the switch.
const STRIP: [i64; 5] = [-8, -4, -1, 0, 4];

/// Height of a crop in the strip, pixels.
const CROP_HEIGHT: u32 = 72;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Standard base64 (RFC 4648) of `bytes`, for `data:` URIs.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A horizontal bar chart: one group of bars per label, one bar per series, values 0..1.
fn bar_chart(
    title: &str,
    labels: &[String],
    series: &[(&str, &str, Vec<f64>)],
    max: f64,
) -> String {
    let row = 14.0 * series.len() as f64 + 8.0;
    let (left, width) = (220.0, 420.0);
    let height = 30.0 + row * labels.len() as f64 + 24.0;
    let mut s = format!(
        "<figure><figcaption>{}</figcaption><svg class=\"chart\" viewBox=\"0 0 {} {height}\" \
         width=\"{}\" height=\"{height}\" role=\"img\">",
        escape(title),
        left + width + 60.0,
        left + width + 60.0
    );
    for (k, (name, colour, _)) in series.iter().enumerate() {
        let x = left + 110.0 * k as f64;
        let _ = write!(
            s,
            "<rect x=\"{x}\" y=\"6\" width=\"10\" height=\"10\" fill=\"{colour}\"/>\
             <text x=\"{}\" y=\"15\">{}</text>",
            x + 14.0,
            escape(name)
        );
    }
    for (i, label) in labels.iter().enumerate() {
        let y0 = 30.0 + row * i as f64;
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            left - 6.0,
            y0 + row / 2.0 + 3.0,
            escape(label)
        );
        for (k, (_, colour, values)) in series.iter().enumerate() {
            let v = values[i];
            let w = (v / max.max(1e-12)).clamp(0.0, 1.0) * width;
            let y = y0 + 14.0 * k as f64;
            let shown = if max <= 1.0 {
                format!("{:.1}", 100.0 * v)
            } else {
                format!("{v}")
            };
            let _ = write!(
                s,
                "<rect x=\"{left}\" y=\"{y}\" width=\"{w:.1}\" height=\"12\" fill=\"{colour}\"/>\
                 <text x=\"{}\" y=\"{}\">{shown}</text>",
                left + w + 4.0,
                y + 10.0
            );
        }
    }
    s.push_str("</svg></figure>");
    s
}

/// The object's ground-truth box in each frame of a sequence, by (frame, id).
type GtIndex = std::collections::HashMap<(u32, u32), BoxLTWH>;

/// A crop of `b` (grown to show some context) from frame `frame`, as a PNG data URI.
fn crop(dir: &Path, frame: u32, b: &BoxLTWH) -> Option<String> {
    let img = image::open(dir.join(format!("{frame:06}.jpg")))
        .ok()?
        .to_rgb8();
    let (w, h) = (img.width() as f64, img.height() as f64);
    let side = (b.width.max(b.height) * 2.0).max(24.0);
    let (cx, cy) = (b.left + b.width / 2.0, b.top + b.height / 2.0);
    let x0 = (cx - side / 2.0).clamp(0.0, (w - 1.0).max(0.0));
    let y0 = (cy - side / 2.0).clamp(0.0, (h - 1.0).max(0.0));
    let cw = side.min(w - x0).max(1.0) as u32;
    let ch = side.min(h - y0).max(1.0) as u32;
    let part = image::imageops::crop_imm(&img, x0 as u32, y0 as u32, cw, ch).to_image();
    let out_w =
        ((cw as f64 / ch as f64) * CROP_HEIGHT as f64).clamp(8.0, 2.0 * CROP_HEIGHT as f64) as u32;
    let small = image::imageops::resize(
        &part,
        out_w,
        CROP_HEIGHT,
        image::imageops::FilterType::Triangle,
    );
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            small.as_raw(),
            out_w,
            CROP_HEIGHT,
            image::ExtendedColorType::Rgb8,
        )
        .ok()?;
    Some(format!("data:image/png;base64,{}", base64(&png)))
}

/// One switch's strip of crops (empty where a frame or the object's box is missing).
fn strip(dir: Option<&Path>, gt: &GtIndex, s: &Switch) -> String {
    let mut out = String::new();
    let Some(dir) = dir else {
        return "<span class=\"none\">no frames next to the ground truth</span>".into();
    };
    for d in STRIP {
        let f = s.frame as i64 + d;
        if f < 1 {
            continue;
        }
        let Some(b) = gt.get(&(f as u32, s.gt)) else {
            continue;
        };
        if let Some(uri) = crop(dir, f as u32, b) {
            let mark = if d == 0 { " class=\"at\"" } else { "" };
            let _ = write!(
                out,
                "<figure{mark}><img src=\"{uri}\" alt=\"frame {f}\"><figcaption>{}</figcaption></figure>",
                if d == 0 { format!("{f} (switch)") } else { format!("{f}") }
            );
        }
    }
    if out.is_empty() {
        out = "<span class=\"none\">the object's frames were not found</span>".into();
    }
    out
}

const STYLE: &str = "body{font:14px system-ui,sans-serif;margin:24px;color:#222;background:#fff}\
h1{font-size:22px}h2{font-size:18px;margin-top:32px}table{border-collapse:collapse}\
th,td{padding:3px 8px;text-align:right;border-bottom:1px solid #ddd}th{cursor:pointer;background:#f2f2f2}\
td:first-child,th:first-child{text-align:left}tr.combined td{font-weight:bold;border-top:2px solid #888}\
svg.chart text{font:11px system-ui,sans-serif}figure{margin:8px 0}figcaption{font-weight:bold;margin-bottom:4px}\
.switch{border:1px solid #ddd;border-radius:6px;padding:8px;margin:8px 0}\
.switch .strip{display:flex;gap:6px;align-items:flex-end}.switch .strip figure{margin:0;text-align:center}\
.switch .strip figcaption{font-weight:normal;font-size:11px}.switch .strip .at img{outline:3px solid #d33}\
.none{color:#888}#errors{color:#b00}";

/// Sorts the metric table by a clicked column; reports script errors on the page.
const SCRIPT: &str = "window.onerror=function(m){document.getElementById('errors').textContent+=m+'\\n';};\
document.querySelectorAll('table.metrics th').forEach(function(th,i){th.onclick=function(){\
var tb=th.closest('table').tBodies[0];var rows=Array.from(tb.rows).filter(function(r){return !r.classList.contains('combined');});\
var comb=Array.from(tb.rows).filter(function(r){return r.classList.contains('combined');});\
var asc=th.dataset.asc!=='1';th.dataset.asc=asc?'1':'0';rows.sort(function(a,b){var x=a.cells[i].textContent,y=b.cells[i].textContent;\
var p=parseFloat(x),q=parseFloat(y);var c=(isNaN(p)||isNaN(q))?x.localeCompare(y):p-q;return asc?c:-c;});\
rows.concat(comb).forEach(function(r){tb.appendChild(r);});};});\
document.body.dataset.ready='1';";

/// The report page for `report` (evaluated on `gt_root`); see the module documentation.
pub fn html_report(report: &EvalReport, gt_root: &Path) -> String {
    let mut seqs: Vec<(&String, &Summary)> = report.sequences.iter().collect();
    let mut page = format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>HomView evaluation</title>\
         <style>{STYLE}</style></head><body><h1>HomView evaluation</h1><p>Ground truth: {} &middot; \
         {} sequences &middot; combined HOTA {:.2}, IDF1 {:.2}, MOTA {:.2}, IDSW {}</p><pre id=\"errors\"></pre>",
        escape(&gt_root.display().to_string()),
        seqs.len(),
        100.0 * report.combined.hota,
        100.0 * report.combined.idf1,
        100.0 * report.combined.mota,
        report.combined.idsw
    );
    // The metric table.
    page.push_str("<h2>Metrics</h2><table class=\"metrics\"><thead><tr>");
    for h in [
        "sequence", "HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN", "Frag",
    ] {
        let _ = write!(page, "<th>{h}</th>");
    }
    page.push_str("</tr></thead><tbody>");
    let row = |name: &str, m: &Summary, class: &str| {
        format!(
            "<tr class=\"{class}\"><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td>\
             <td>{:.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(name),
            100.0 * m.hota,
            100.0 * m.det_a,
            100.0 * m.ass_a,
            100.0 * m.mota,
            100.0 * m.idf1,
            m.idsw,
            m.fp,
            m.fn_,
            m.frag
        )
    };
    for (name, m) in &seqs {
        page.push_str(&row(name, m, ""));
    }
    page.push_str(&row("COMBINED", &report.combined, "combined"));
    page.push_str("</tbody></table>");
    // Charts.
    let labels: Vec<String> = seqs.iter().map(|(n, _)| n.to_string()).collect();
    let pick = |f: fn(&Summary) -> f64| seqs.iter().map(|(_, m)| f(m)).collect::<Vec<f64>>();
    page.push_str("<h2>Per sequence</h2>");
    page.push_str(&bar_chart(
        "HOTA / IDF1 / MOTA (%)",
        &labels,
        &[
            ("HOTA", "#3b6fb6", pick(|m| m.hota)),
            ("IDF1", "#e08a2c", pick(|m| m.idf1)),
            ("MOTA", "#4a9a5b", pick(|m| m.mota.max(0.0))),
        ],
        1.0,
    ));
    let switches = report.switches();
    let count = |name: &str, k: super::clear::SwitchKind| {
        switches
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0, |(_, v)| v.iter().filter(|s| s.kind == k).count()) as f64
    };
    use super::clear::SwitchKind::{NewTrack, Swap, TakenAfterGap};
    let classes: Vec<(&str, &str, Vec<f64>)> = [
        ("swap", "#b5495b", Swap),
        ("gap+old", "#7b5ea7", TakenAfterGap),
        ("new", "#2a9d8f", NewTrack),
    ]
    .into_iter()
    .map(|(n, c, k)| (n, c, labels.iter().map(|l| count(l, k)).collect()))
    .collect();
    let most = classes
        .iter()
        .flat_map(|(_, _, v)| v.iter().copied())
        .fold(1.0, f64::max);
    page.push_str(&bar_chart(
        "Identity switches by class (swap: two tracks exchange an object tracked in the previous \
         frame; gap+old: after a gap an existing track takes it; new: a new track takes it)",
        &labels,
        &classes,
        most,
    ));
    // The gallery: worst sequences (lowest HOTA) first.
    seqs.sort_by(|a, b| a.1.hota.total_cmp(&b.1.hota).then(a.0.cmp(b.0)));
    let total: usize = switches.iter().map(|(_, v)| v.len()).sum();
    let _ = write!(
        page,
        "<h2>Identity switches</h2><p>{total} in all; the first {} shown, worst sequences first. \
         Each strip: the ground-truth object in frames before and after the switch (outlined: \
         the switch frame).</p>",
        total.min(GALLERY_LIMIT)
    );
    let mut shown = 0;
    for (name, _) in &seqs {
        let Some((_, list)) = switches.iter().find(|(n, _)| n == *name) else {
            continue;
        };
        if list.is_empty() || shown >= GALLERY_LIMIT {
            continue;
        }
        let dir = gt_root.join(name.as_str()).join("img1");
        let dir = dir.is_dir().then_some(dir);
        let gt: GtIndex = crate::io::read_gt(&gt_root.join(name.as_str()).join("gt/gt.txt"), None)
            .map(|rows| {
                rows.rows
                    .into_iter()
                    .map(|g| ((g.frame, g.id), g.bbox))
                    .collect()
            })
            .unwrap_or_default();
        for s in list.iter().take(GALLERY_LIMIT - shown) {
            let _ = write!(
                page,
                "<div class=\"switch\"><div>{} &middot; frame {} &middot; object {} &middot; track {} \
                 &rarr; {} &middot; <b>{}</b></div><div class=\"strip\">{}</div></div>",
                escape(name),
                s.frame,
                s.gt,
                s.from,
                s.to,
                s.kind.name(),
                strip(dir.as_deref(), &gt, s)
            );
            shown += 1;
        }
    }
    let _ = writeln!(page, "<script>{SCRIPT}</script></body></html>");
    page
}

#[cfg(test)]
mod tests {
    use super::base64;

    #[test]
    fn base64_matches_rfc_4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }
}
