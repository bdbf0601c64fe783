//! `homview eval`: scores `RES/<seq>.txt` against `GT/<seq>/gt/gt.txt` (or VisDrone's
//! `GT/annotations/<seq>.txt`), per sequence and combined, as a table and as JSON.

use std::path::{Path, PathBuf};

use super::protocol::{evaluate_sequence, Protocol};
use super::{Stats, Summary};
use crate::io::mot::{read_gt, read_results};
use crate::io::IoError;
use crate::io::SeqInfo;

/// What `homview eval` scores: a ground-truth root, a results folder, which sequences, which protocol.
pub struct EvalRequest {
    /// Folder of sequences (`<seq>/gt/gt.txt`) or VisDrone annotations (`annotations/<seq>.txt`).
    pub gt_root: PathBuf,
    /// Folder of results, `<seq>.txt`.
    pub res_dir: PathBuf,
    /// Sequence names to score (default: every sequence under `gt_root`).
    pub seqs: Option<Vec<String>>,
    /// How boxes and classes count.
    pub protocol: Protocol,
    /// Score a missing results file as an empty tracker (with a warning) instead of failing.
    pub allow_missing: bool,
}

/// Where identity switches and fragmentations come from, for one sequence (and class).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Explain {
    /// Identity switches in all.
    pub idsw: u64,
    /// Two tracks exchange an object that was matched in the previous frame.
    pub swap_while_tracked: u64,
    /// After a gap, an existing track picks the object up.
    pub taken_after_gap: u64,
    /// A newly born track takes the object (the lost track was not recovered).
    pub new_track: u64,
    /// Fragmentations (a trajectory interrupted and resumed).
    pub frag: u64,
}

impl Explain {
    fn of(c: &super::clear::Clear) -> Self {
        Self {
            idsw: c.idsw,
            swap_while_tracked: c.idsw_swap,
            taken_after_gap: c.idsw_taken_after_gap,
            new_track: c.idsw_new_track,
            frag: c.frag,
        }
    }
}

/// The scores of an evaluation run.
#[derive(Debug, serde::Serialize)]
pub struct EvalReport {
    /// Per sequence.
    pub sequences: std::collections::BTreeMap<String, Summary>,
    /// All sequences combined with TrackEval's rules.
    pub combined: Summary,
    /// VisDrone only: every class combined over the sequences.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub classes: std::collections::BTreeMap<String, Summary>,
    #[serde(skip)]
    /// Problems that did not stop the run (a missing results file scores as empty, ...).
    pub warnings: Vec<String>,
    #[serde(skip)]
    /// Sequence names in the order they were scored.
    pub order: Vec<String>,
    /// The ground truth's layout (MOTChallenge, VisDrone-MOT, UAVDT), shown in the table.
    #[serde(skip)]
    pub gt_format: Option<GtFormat>,
    /// The protocol the figures were computed under, shown in the table.
    #[serde(skip)]
    pub protocol: Protocol,
    /// Per sequence (and `"<seq> <class>"` under the VisDrone protocol, and `"COMBINED"`): where
    /// the identity switches come from. Filled by [`EvalReport::explain`].
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub explain: std::collections::BTreeMap<String, Explain>,
    /// The counts behind `explain`, kept for [`EvalReport::explain`].
    #[serde(skip)]
    clear_counts: Vec<(String, super::clear::Clear)>,
    /// `--protocol visdrone`: the official toolkit's figures (tasks 4B and 4A), beside which
    /// `sequences`, `classes` and `combined` hold TrackEval's HOTA, CLEAR and Identity on the
    /// same cleaned boxes, per class.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visdrone: Option<super::visdrone::VisdroneReport>,
}

/// One sequence's files as the VisDrone toolkit reads them: every field a number, the frames'
/// size and count from the sequence folder's `*.jpg`.
fn visdrone_sequence(
    root: &Path,
    seq: &str,
    gt_file: &Path,
    format: GtFormat,
    res_file: &Path,
) -> Result<super::visdrone::SequenceFiles, IoError> {
    use super::visdrone::clean::{col, gt_row, read_rows};
    let gt = match format {
        GtFormat::Uavdt => read_ground_truth(root, seq, gt_file, format, None)?
            .iter()
            .map(gt_row)
            .collect(),
        _ => read_rows(gt_file)?,
    };
    let res = if res_file.exists() {
        read_rows(res_file)?
    } else {
        Vec::new()
    };
    // A results file written without classes would silently score nothing per class.
    if let Some(r) = res.iter().find(|r| r[col::CLASS] < 0.0) {
        return Err(IoError::invalid(
            res_file,
            format!(
                "track {} in frame {} has no class (-1): the VisDrone protocol scores per class \
                 (write results with their class column, `--visdrone`)",
                r[col::ID],
                r[col::FRAME]
            ),
        ));
    }
    let (size, images) = super::visdrone::find_frames(root, seq)?;
    Ok(super::visdrone::SequenceFiles {
        name: seq.to_string(),
        gt,
        res,
        size,
        images,
    })
}

/// The layout of a ground-truth file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GtFormat {
    /// MOTChallenge `<seq>/gt/gt.txt`.
    Mot,
    /// VisDrone-MOT `annotations/<seq>.txt`.
    Visdrone,
    /// UAVDT `GT/<seq>_gt_whole.txt` (with `GT/<seq>_gt_ignore.txt`).
    Uavdt,
}

impl GtFormat {
    /// The name shown in reports.
    pub fn name(&self) -> &'static str {
        match self {
            GtFormat::Mot => "MOTChallenge",
            GtFormat::Visdrone => "VisDrone-MOT",
            GtFormat::Uavdt => "UAVDT",
        }
    }
}

fn gt_path(root: &Path, seq: &str) -> Option<(PathBuf, GtFormat)> {
    let mot = root.join(seq).join("gt").join("gt.txt");
    if mot.exists() {
        return Some((mot, GtFormat::Mot));
    }
    let vd = root.join("annotations").join(format!("{seq}.txt"));
    if vd.exists() {
        return Some((vd, GtFormat::Visdrone));
    }
    let ua = root.join("GT").join(format!("{seq}_gt_whole.txt"));
    ua.exists().then_some((ua, GtFormat::Uavdt))
}

/// Ground truth of one sequence in its format; UAVDT's ignore regions join as class 0 rows
/// (what the VisDrone protocol treats as ignored regions).
fn read_ground_truth(
    root: &Path,
    seq: &str,
    file: &Path,
    format: GtFormat,
    seq_len: Option<u32>,
) -> Result<Vec<crate::io::mot::GtBox>, IoError> {
    Ok(match format {
        GtFormat::Mot => read_gt(file, seq_len)?.rows,
        GtFormat::Visdrone => crate::io::visdrone::read_annotations(file)?.rows,
        GtFormat::Uavdt => {
            let mut rows = crate::io::uavdt::read_annotations(file)?.rows;
            let ignore = root.join("GT").join(format!("{seq}_gt_ignore.txt"));
            if ignore.exists() {
                for mut g in crate::io::uavdt::read_annotations(&ignore)?.rows {
                    g.class = 0;
                    rows.push(g);
                }
                rows.sort_by_key(|g| g.frame);
            }
            rows
        }
    })
}

fn discover(root: &Path) -> Result<Vec<String>, IoError> {
    let mut seqs = Vec::new();
    let rd = std::fs::read_dir(root).map_err(|e| IoError::file(root, e))?;
    for e in rd {
        let p = e.map_err(|e| IoError::file(root, e))?.path();
        // Hidden folders (an interrupted `homview synth` leaves `.<seq>.tmp-PID/`) are not
        // sequences.
        if p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        {
            continue;
        }
        if p.join("gt").join("gt.txt").exists() {
            seqs.push(
                p.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
            );
        }
    }
    let ann = root.join("annotations");
    if seqs.is_empty() && ann.is_dir() {
        for e in std::fs::read_dir(&ann).map_err(|e| IoError::file(&ann, e))? {
            let p = e.map_err(|e| IoError::file(&ann, e))?.path();
            let hidden = p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'));
            // The toolkit writes `<seq>_clean.txt` beside each annotation: not a sequence.
            let clean = p
                .file_stem()
                .is_some_and(|n| n.to_string_lossy().ends_with("_clean"));
            if !hidden && !clean && p.extension().and_then(|x| x.to_str()) == Some("txt") {
                seqs.push(
                    p.file_stem()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into_owned(),
                );
            }
        }
    }
    let uavdt = root.join("GT");
    if seqs.is_empty() && uavdt.is_dir() {
        for e in std::fs::read_dir(&uavdt).map_err(|e| IoError::file(&uavdt, e))? {
            let p = e.map_err(|e| IoError::file(&uavdt, e))?.path();
            let name = p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            if let Some(seq) = name.strip_suffix("_gt_whole.txt") {
                seqs.push(seq.to_string());
            }
        }
    }
    seqs.sort();
    if seqs.is_empty() {
        return Err(IoError::invalid(
            root,
            "no sequences found (expected <seq>/gt/gt.txt, annotations/<seq>.txt or GT/<seq>_gt_whole.txt)",
        ));
    }
    Ok(seqs)
}

/// Scores every requested sequence of `req.gt_root` against `req.res_dir`.
pub fn evaluate_dirs(req: &EvalRequest) -> Result<EvalReport, IoError> {
    if !req.res_dir.is_dir() {
        return Err(IoError::invalid(
            &req.res_dir,
            "results folder not found (--res-dir)",
        ));
    }
    let seqs = match &req.seqs {
        Some(s) => {
            let mut seen = std::collections::HashSet::new();
            if let Some(d) = s.iter().find(|x| !seen.insert(x.as_str())) {
                return Err(IoError::invalid(
                    &req.gt_root,
                    format!("sequence {d:?} named twice in --seqs"),
                ));
            }
            s.clone()
        }
        None => discover(&req.gt_root)?,
    };
    let mut report = EvalReport {
        sequences: Default::default(),
        combined: Summary::default(),
        classes: Default::default(),
        warnings: Vec::new(),
        order: seqs.clone(),
        gt_format: None,
        protocol: req.protocol,
        explain: Default::default(),
        clear_counts: Vec::new(),
        visdrone: None,
    };
    let mut total = Stats::default();
    let mut class_totals: std::collections::BTreeMap<&'static str, Stats> = Default::default();
    let mut visdrone_files = Vec::new();
    let mut results = Vec::new();
    for seq in &seqs {
        let (gt_file, format) = gt_path(&req.gt_root, seq).ok_or_else(|| {
            IoError::invalid(
                &req.gt_root.join(seq),
                "no gt/gt.txt (nor annotations/<seq>.txt, GT/<seq>_gt_whole.txt) for this sequence",
            )
        })?;
        if report.gt_format.is_some_and(|f| f != format) {
            return Err(IoError::invalid(
                &gt_file,
                "ground truth of mixed layouts in one root",
            ));
        }
        report.gt_format = Some(format);
        // VisDrone and UAVDT have classes and ignored regions: scored as the VisDrone toolkit
        // does unless a protocol was asked for.
        let protocol = match (req.protocol, format) {
            (Protocol::Default, GtFormat::Visdrone | GtFormat::Uavdt) => Protocol::Visdrone,
            (p, _) => p,
        };
        report.protocol = protocol;
        let ini = req.gt_root.join(seq).join("seqinfo.ini");
        let seq_len = if ini.exists() {
            Some(SeqInfo::read(&ini)?.length)
        } else {
            None
        };
        let res_file = req.res_dir.join(format!("{seq}.txt"));
        if !res_file.exists() && !req.allow_missing {
            return Err(IoError::invalid(
                &res_file,
                "results file missing (--allow-missing scores it as an empty tracker)",
            ));
        }
        if !res_file.exists() {
            report.warnings.push(format!(
                "{}: missing, scored as an empty tracker",
                res_file.display()
            ));
        }
        if protocol == Protocol::Visdrone {
            visdrone_files.push(visdrone_sequence(
                &req.gt_root,
                seq,
                &gt_file,
                format,
                &res_file,
            )?);
            continue;
        }
        let gt = read_ground_truth(&req.gt_root, seq, &gt_file, format, seq_len)?;
        let res = if res_file.exists() {
            read_results(&res_file, seq_len)?.rows
        } else {
            Vec::new()
        };
        // Frames past the last box hold nothing and change no metric: the work (and memory) is
        // sized by the files' contents, not by seqLength (which the readers checked rows against).
        let frames = gt
            .iter()
            .map(|g| g.frame)
            .chain(res.iter().map(|r| r.frame))
            .max()
            .unwrap_or(0) as usize;
        let r = evaluate_sequence(seq, &gt, &res, frames, protocol).map_err(|m| {
            let file = if m.in_ground_truth {
                &gt_file
            } else {
                &res_file
            };
            IoError::invalid(file, m.message)
        })?;
        results.push((seq.clone(), r));
    }
    if !visdrone_files.is_empty() {
        let vd = super::visdrone::evaluate(&visdrone_files);
        for (seq, classes) in &vd.cleaned {
            let r = super::protocol::evaluate_cleaned_classes(seq, classes).map_err(|m| {
                IoError::invalid(&req.res_dir.join(format!("{seq}.txt")), m.message)
            })?;
            results.push((seq.clone(), r));
        }
        report.visdrone = Some(vd);
    }
    for (seq, r) in &results {
        let protocol = report.protocol;
        // Per sequence (and combined, below) the counts are summed over classes, as the
        // VisDrone toolkit aggregates.
        report.sequences.insert(seq.clone(), r.stats.summary());
        report
            .clear_counts
            .push((seq.clone(), r.stats.clear.clone()));
        for (cname, st) in &r.per_class {
            report
                .clear_counts
                .push((format!("{seq} {cname}"), st.clear.clone()));
        }
        if protocol == Protocol::Visdrone {
            for (n, s) in &r.per_class {
                class_totals.entry(*n).or_default().add(s);
            }
        }
        total.add(&r.stats);
    }
    for (n, s) in &class_totals {
        report.classes.insert(n.to_string(), s.summary());
    }
    report.combined = total.summary();
    report
        .clear_counts
        .push(("COMBINED".into(), total.clear.clone()));
    Ok(report)
}

impl EvalReport {
    /// Each sequence's identity switches, in frame order (from the CLEAR matching).
    pub fn switches(&self) -> Vec<(String, Vec<super::clear::Switch>)> {
        self.clear_counts
            .iter()
            .filter(|(k, _)| self.sequences.contains_key(k))
            .map(|(k, c)| (k.clone(), c.switches.clone()))
            .collect()
    }

    /// Fills [`Self::explain`] (so the JSON has it) and returns it as a table: per sequence
    /// (and class), identity switches by cause and fragmentations.
    pub fn explain(&mut self) -> String {
        self.explain = self
            .clear_counts
            .iter()
            .map(|(k, c)| (k.clone(), Explain::of(c)))
            .collect();
        let mut s = format!(
            "{:<32} {:>6} {:>8} {:>8} {:>8} {:>6}\n",
            "identity switches", "IDSW", "swap", "gap+old", "new", "Frag"
        );
        for (k, _) in &self.clear_counts {
            let e = &self.explain[k];
            s.push_str(&format!(
                "{:<32} {:>6} {:>8} {:>8} {:>8} {:>6}\n",
                k, e.idsw, e.swap_while_tracked, e.taken_after_gap, e.new_track, e.frag
            ));
        }
        s.push_str(
            "swap: two tracks exchange an object matched in the previous frame; gap+old: after a \
             gap an existing track picks it up; new: a newly born track takes it\n",
        );
        s
    }

    /// A readable table: one row per sequence, then COMBINED (and VisDrone's classes); under
    /// `--protocol visdrone` the toolkit's tables first.
    pub fn table(&self) -> String {
        let mut s = match self.gt_format {
            Some(f) => format!(
                "ground truth: {}, protocol: {}\n",
                f.name(),
                match self.protocol {
                    Protocol::Default => "default",
                    Protocol::Mot17 => "mot17",
                    Protocol::Visdrone => "visdrone (the official toolkit's rules)",
                }
            ),
            None => String::new(),
        };
        if let Some(vd) = &self.visdrone {
            s.push_str(&vd.table());
            s.push_str(
                "\nTrackEval's HOTA, CLEAR and Identity on the same cleaned boxes, per class, counts \
                 summed over classes:\n",
            );
        }
        s += &format!(
            "{:<24} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7} {:>7} {:>7} {:>5} {:>5} {:>5} {:>6}\n",
            "sequence", "HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDF1", "IDP", "IDSW", "FP", "FN", "MT", "PT", "ML", "Frag"
        );
        let row = |name: &str, m: &Summary| {
            format!(
                "{:<24} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>7} {:>7} {:>7} {:>5} {:>5} {:>5} {:>6}\n",
                name,
                100.0 * m.hota,
                100.0 * m.det_a,
                100.0 * m.ass_a,
                100.0 * m.loc_a,
                100.0 * m.mota,
                100.0 * m.motp,
                100.0 * m.idf1,
                100.0 * m.idp,
                m.idsw,
                m.fp,
                m.fn_,
                m.mt,
                m.pt,
                m.ml,
                m.frag
            )
        };
        for name in &self.order {
            if let Some(m) = self.sequences.get(name) {
                s.push_str(&row(name, m));
            }
        }
        for (c, m) in &self.classes {
            s.push_str(&row(&format!("class {c}"), m));
        }
        s.push_str(&row("COMBINED", &self.combined));
        s.push_str("(percentages; JSON gives fractions)\n");
        s
    }
}
