//! Sequence I/O: good files parse; malformed ones fail with file, line and field named.

mod common;

use std::path::{Path, PathBuf};

use homview::io::{self, IoError};

fn tmpdir(name: &str) -> common::TestDir {
    common::tmpdir("io", name)
}

fn write(p: &Path, s: &str) -> PathBuf {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, s).unwrap();
    p.to_path_buf()
}

fn parse_err(e: IoError) -> io::ParseError {
    match e {
        IoError::Parse(p) => p,
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn detections_parse_and_sort_out_of_order_frames() {
    let d = tmpdir("det-ok");
    let p = write(
        &d.join("det.txt"),
        "3,-1,10,20,30,40,0.9,4,-1,-1\n1,-1,1.5,2.5,3,4,0.3,1,-1,-1\n\n2,-1,5,5,5,5,0.5\n",
    );
    let rows = io::read_detections(&p, Some(3)).unwrap();
    let frames: Vec<u32> = rows.rows.iter().map(|d| d.frame).collect();
    assert_eq!(frames, vec![1, 2, 3]);
    assert_eq!(rows.rows[0].bbox.left, 1.5);
    assert_eq!(rows.rows[0].class, 1);
    assert_eq!(rows.rows[1].class, -1, "class is optional");
    assert_eq!(rows.rows[2].score, 0.9);
}

#[test]
fn empty_files_give_no_rows() {
    let d = tmpdir("empty");
    let p = write(&d.join("det.txt"), "");
    assert!(io::read_detections(&p, None).unwrap().rows.is_empty());
    let g = write(&d.join("gt.txt"), "\n\n");
    assert!(io::read_gt(&g, None).unwrap().rows.is_empty());
    let r = write(&d.join("res.txt"), "");
    assert!(io::read_results(&r, None).unwrap().rows.is_empty());
}

#[test]
fn malformed_lines_name_file_line_and_field() {
    let d = tmpdir("bad");
    let p = write(
        &d.join("det.txt"),
        "1,-1,10,20,30,40,0.9\n2,-1,10,abc,30,40,0.9\n",
    );
    let e = parse_err(io::read_detections(&p, None).unwrap_err());
    assert_eq!((e.line, e.field), (2, "top"));
    assert_eq!(e.file, p);
    let msg = e.to_string();
    assert!(msg.contains("det.txt:2") && msg.contains("top"), "{msg}");

    let p = write(&d.join("short.txt"), "1,-1,10,20\n");
    let e = parse_err(io::read_detections(&p, None).unwrap_err());
    assert_eq!((e.line, e.field), (1, "width"));

    let p = write(&d.join("frame.txt"), "1.5,1,10,20,30,40,1,1,1\n");
    let e = parse_err(io::read_gt(&p, None).unwrap_err());
    assert_eq!(e.field, "frame");

    let p = write(&d.join("zero.txt"), "0,1,10,20,30,40,1,1,1\n");
    let e = parse_err(io::read_gt(&p, None).unwrap_err());
    assert_eq!(e.field, "frame");

    let p = write(
        &d.join("past.txt"),
        "1,1,10,20,30,40,1,1,1\n9,1,10,20,30,40,1,1,1\n",
    );
    let e = parse_err(io::read_gt(&p, Some(5)).unwrap_err());
    assert_eq!((e.line, e.field), (2, "frame"));

    let p = write(&d.join("nan.txt"), "1,-1,NaN,20,30,40,0.9\n");
    let e = parse_err(io::read_detections(&p, None).unwrap_err());
    assert_eq!(e.field, "left");
}

#[test]
fn negative_sizes_are_errors_and_zero_sizes_are_dropped_from_detections() {
    let d = tmpdir("sizes");
    let p = write(&d.join("neg.txt"), "1,-1,10,20,-3,40,0.9\n");
    let e = parse_err(io::read_detections(&p, None).unwrap_err());
    assert_eq!(e.field, "width");
    let p = write(&d.join("negh.txt"), "1,7,10,20,3,-1,1,1,1\n");
    let e = parse_err(io::read_gt(&p, None).unwrap_err());
    assert_eq!(e.field, "height");
    let p = write(
        &d.join("zero.txt"),
        "1,-1,10,20,0,40,0.9\n1,-1,10,20,5,5,0.9\n",
    );
    let rows = io::read_detections(&p, None).unwrap();
    assert_eq!(rows.rows.len(), 1);
    assert_eq!(rows.dropped, vec![(1, "zero-size box".to_string())]);
    // Ground truth keeps zero-size rows: evaluation must count what TrackEval counts.
    let p = write(&d.join("zgt.txt"), "1,1,10,20,0,40,1,1,1\n");
    assert_eq!(io::read_gt(&p, None).unwrap().rows.len(), 1);
}

#[test]
fn seqinfo_and_sequence_folder() {
    let d = tmpdir("seq");
    write(
        &d.join("seqinfo.ini"),
        "[Sequence]\nname=abc\nimDir=img1\nframeRate=25\nseqLength=2\nimWidth=8\nimHeight=6\nimExt=.png\n",
    );
    // Without its image folder the sequence is frameless (detections alone, seqLength frames);
    // with the folder, seqLength must match the frames present: one of two, then both.
    let frameless = io::Sequence::open(&d).unwrap();
    assert!(frameless.is_frameless() && frameless.frameless == Some(2));
    assert_eq!((frameless.width, frameless.height), (8, 6));
    std::fs::create_dir_all(d.join("img1")).unwrap();
    image::RgbImage::from_pixel(8, 6, image::Rgb([1, 2, 3]))
        .save(d.join("img1/000001.png"))
        .unwrap();
    let msg = io::Sequence::open(&d).unwrap_err().to_string();
    assert!(
        msg.contains("seqLength=2") && msg.contains("holds 1 frames"),
        "{msg}"
    );
    image::RgbImage::from_pixel(8, 6, image::Rgb([1, 2, 3]))
        .save(d.join("img1/000002.png"))
        .unwrap();
    let seq = io::Sequence::open(&d).unwrap();
    assert_eq!(
        (seq.name.as_str(), seq.width, seq.height, seq.len()),
        ("abc", 8, 6, 2)
    );
    assert!(seq.frames[1].ends_with("img1/000002.png"));
    // Frame 2 goes away after opening.
    std::fs::remove_file(d.join("img1/000002.png")).unwrap();
    // Frame 2 is missing: the prefetcher yields frame 1, then an error naming frame 2's path.
    let mut it = io::FramePrefetcher::new(seq.frames.clone(), Some((8, 6)), 2);
    let f1 = it.next().unwrap().unwrap();
    assert_eq!((f1.number, f1.width, f1.rgba.len()), (1, 8, 8 * 6 * 4));
    let e = it.next().unwrap().expect_err("missing frame is an error");
    let msg = e.to_string();
    assert!(
        msg.contains("000002.png") && msg.contains("missing"),
        "{msg}"
    );
    assert!(it.next().is_none());

    // A frame of the wrong size is an error too.
    image::RgbImage::from_pixel(9, 6, image::Rgb([1, 2, 3]))
        .save(d.join("img1/000002.png"))
        .unwrap();
    let mut it = io::FramePrefetcher::new(seq.frames.clone(), Some((8, 6)), 1);
    assert!(it.next().unwrap().is_ok());
    let msg = it.next().unwrap().err().unwrap().to_string();
    assert!(msg.contains("9x6") && msg.contains("expected 8x6"), "{msg}");

    let bad = write(
        &d.join("bad/seqinfo.ini"),
        "[Sequence]\nname=x\nframeRate=25\n",
    );
    let msg = io::SeqInfo::read(&bad).unwrap_err().to_string();
    assert!(msg.contains("seqLength"), "{msg}");
    let bad = write(
        &d.join("bad2/seqinfo.ini"),
        "[Sequence]\nframeRate=fast\nseqLength=1\nimWidth=1\nimHeight=1\n",
    );
    let e = parse_err(io::SeqInfo::read(&bad).unwrap_err());
    assert_eq!((e.line, e.field), (2, "frameRate"));
}

#[test]
fn visdrone_and_uavdt_annotations() {
    let d = tmpdir("vd");
    let p = write(
        &d.join("uav0000.txt"),
        "2,5,10,20,30,40,1,4,0,1\n1,0,0,0,50,50,0,0,0,0\n",
    );
    let rows = io::visdrone::read_annotations(&p).unwrap();
    assert_eq!(rows.rows[0].frame, 1);
    assert_eq!((rows.rows[0].flag, rows.rows[0].class), (0, 0));
    assert_eq!((rows.rows[1].id, rows.rows[1].class), (5, 4));
    assert!(rows.rows[1].visibility < 1.0);
    let bad = write(&d.join("bad.txt"), "1,5,10,20,30,40,1\n");
    assert_eq!(
        parse_err(io::visdrone::read_annotations(&bad).unwrap_err()).field,
        "category"
    );

    let p = write(&d.join("M0101_gt_whole.txt"), "1,1,10,20,30,40,1,1,2\n");
    let rows = io::uavdt::read_annotations(&p).unwrap();
    assert_eq!(rows.rows[0].class, 6, "UAVDT truck maps to VisDrone truck");
}

#[test]
fn results_round_trip_through_the_atomic_writer() {
    let d = tmpdir("res");
    let rows = vec![
        homview::detection::TrackRow {
            frame: 1,
            id: 3,
            bbox: homview::geometry::BoxLTWH {
                left: 1.25,
                top: 2.0,
                width: 10.5,
                height: 20.0,
            },
            score: 0.9,
            class: 4,
        },
        homview::detection::TrackRow {
            frame: 2,
            id: 3,
            bbox: homview::geometry::BoxLTWH {
                left: -3.0,
                top: 2.0,
                width: 10.0,
                height: 20.0,
            },
            score: 1.0,
            class: 4,
        },
    ];
    let p = d.join("out/seq.txt");
    io::write_mot_results(&p, &rows).unwrap();
    let back = io::read_results(&p, None).unwrap();
    assert_eq!(back.rows.len(), 2);
    assert_eq!(back.rows[0].bbox, rows[0].bbox);
    assert_eq!(back.rows[1].bbox.left, -3.0);
    let leftovers: Vec<_> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "no temporary file left: {leftovers:?}");
    io::write_visdrone_results(&d.join("vd.txt"), &rows).unwrap();
    let text = std::fs::read_to_string(d.join("vd.txt")).unwrap();
    assert!(text.starts_with("1,3,1.25,2,10.5,20,0.9,4,-1,-1"), "{text}");
}
