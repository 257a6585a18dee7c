//! The front end on the 95 real EuRoC V1_01 frames (the MAV nearly still), with their calibration
//! from config/euroc.yaml and no INS prior: the features cover the image and survive the sequence.
use icgvins::config::Config;
use icgvins::frontend::Frontend;
use icgvins::io::png_image::read_gray_png;
use icgvins::vision::{GrayImage, OpenCvOps};
use std::collections::HashSet;

mod common;

#[test]
fn euroc_frames_are_covered_and_tracked_to_the_end() {
    let Some(dir) = common::data_file("euroc_v101/mav0/cam0/data") else { return };
    let cfg = Config::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/euroc.yaml"))).unwrap();
    let (camera, ex) = cfg.camera().unwrap();
    let mut fe = Frontend::new(OpenCvOps::default(), camera, ex, cfg.frontend_options());
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().map(|x| x == "png").unwrap_or(false))
        .collect();
    files.sort();
    assert_eq!(files.len(), 95);
    let mut first: Option<HashSet<u64>> = None;
    let mut ms = Vec::new();
    for f in &files {
        let t = f.file_stem().unwrap().to_str().unwrap().parse::<f64>().unwrap() * 1e-9;
        let img = read_gray_png(f).unwrap();
        let out = fe.process(t, &img, None).unwrap();
        ms.push(out.stats.total_ms);
        if first.is_none() {
            let cells: HashSet<usize> = out.observations.iter().filter_map(|o| fe.grid().cell_of(&o.px)).collect();
            let covered = cells.len() as f64 / fe.grid().cells() as f64;
            println!(
                "first frame: {} features in {} of {} grid cells ({:.0} %)",
                out.observations.len(),
                cells.len(),
                fe.grid().cells(),
                100.0 * covered
            );
            assert!(out.observations.len() >= 100, "{} features", out.observations.len());
            assert!(covered >= 0.8, "{:.0} % of the cells", 100.0 * covered);
            first = Some(out.observations.iter().map(|o| o.id).collect());
        }
    }
    let first = first.unwrap();
    let alive = fe.features().iter().filter(|o| first.contains(&o.id)).count();
    let frac = alive as f64 / first.len() as f64;
    ms.sort_by(|a, b| a.total_cmp(b));
    println!(
        "after 95 frames {alive} of the first {} features still tracked ({:.0} %); median {:.2} ms/frame",
        first.len(),
        100.0 * frac,
        ms[ms.len() / 2]
    );
    assert!(frac >= 0.8, "{:.0} % still tracked", 100.0 * frac);
}

/// Unusable images are errors the caller counts, never a panic, and the front end goes on.
#[test]
fn bad_images_are_errors_not_panics() {
    let cfg = Config::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/euroc.yaml"))).unwrap();
    let (camera, ex) = cfg.camera().unwrap();
    let mut fe = Frontend::new(OpenCvOps::default(), camera, ex, cfg.frontend_options());
    let black = GrayImage::new(752, 480, vec![0; 752 * 480]).unwrap();
    assert!(fe.process(0.0, &black, None).is_err());
    let small = GrayImage::new(320, 240, (0..320 * 240).map(|i| (i * 7 % 251) as u8).collect()).unwrap();
    assert!(fe.process(0.05, &small, None).is_err());
    assert!(icgvins::vision::decode_compressed(b"not a jpeg").is_err());
    assert!(icgvins::vision::decode_compressed(&[]).is_err());
    assert!(GrayImage::from_raw(752, 480, 752, "yuv422", false, &[0; 100]).is_err());
    // A good image after the bad ones is processed.
    let texture: Vec<u8> = (0..752 * 480)
        .map(|i| {
            let (x, y) = (i % 752, i / 752);
            if (x / 16 + y / 16) % 2 == 0 {
                40
            } else {
                200
            }
        })
        .collect();
    let ok = fe.process(0.1, &GrayImage::new(752, 480, texture).unwrap(), None).unwrap();
    assert!(ok.stats.features > 50, "{}", ok.stats.features);
}

/// The replay runs each frame's corner detection after its result went out (`process_deferred`,
/// then `detect_pending`): the tracks, keyframes and observations are those of `process`.
#[test]
fn deferred_detection_gives_the_same_front_end() {
    let Some(dir) = common::data_file("euroc_v101/mav0/cam0/data") else { return };
    let cfg = Config::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/euroc.yaml"))).unwrap();
    let (camera, ex) = cfg.camera().unwrap();
    let mut whole = Frontend::new(OpenCvOps::default(), camera.clone(), ex, cfg.frontend_options());
    let mut split = Frontend::new(OpenCvOps::default(), camera, ex, cfg.frontend_options());
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().map(|x| x == "png").unwrap_or(false))
        .collect();
    files.sort();
    let (mut inserted, mut late_new) = (0, 0);
    for f in &files {
        let t = f.file_stem().unwrap().to_str().unwrap().parse::<f64>().unwrap() * 1e-9;
        let img = read_gray_png(f).unwrap();
        let a = whole.process(t, &img, None).unwrap();
        let mut b = split.process_deferred(t, &img, None).unwrap();
        let late = split.detect_pending();
        if let Some(l) = &late {
            if b.kind != icgvins::measurements::FrameKind::Tracking {
                b.observations.extend(l.observations.iter().copied());
            }
            late_new += l.new;
        }
        assert_eq!((a.kind, a.keyframe), (b.kind, b.keyframe), "t={t}");
        assert_eq!(a.observations, b.observations, "t={t}");
        assert_eq!(a.new_landmarks, b.new_landmarks, "t={t}");
        assert_eq!(a.stats.new, late.map(|l| l.new).unwrap_or(0), "t={t}");
        inserted += (a.kind != icgvins::measurements::FrameKind::Tracking) as usize;
    }
    assert_eq!(whole.features(), split.features());
    println!("{inserted} keyframes and observation frames, {late_new} corners found after their frame's result");
    assert!(inserted >= 5 && late_new > 100, "{inserted} frames, {late_new} late corners");
}
