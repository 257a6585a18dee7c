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

/// Stereo on the 95 real pairs (issue 20), calibrated by their own `sensor.yaml`: cam0's corners
/// found in cam1 by KLT, kept by the backward track and the epipolar test; their distance from the
/// epipolar line is the calibration's and the tracker's error together, and the depths of a
/// feature in consecutive pairs agree (the MAV moves 2.2 cm over all 95).
#[test]
fn euroc_stereo_pairs_match_on_their_epipolar_lines() {
    use icgvins::frontend::stereo::{match_pair, StereoOptions, StereoRig};
    use icgvins::vision::ops::{CellRequest, ImageOps};
    let (Some(dir0), Some(dir1)) = (common::data_file("euroc_v101/mav0/cam0"), common::data_file("euroc_v101/mav0/cam1")) else { return };
    let (cam0, ex0) = icgvins::io::euroc::read_camera_sensor(&dir0.join("sensor.yaml")).unwrap();
    let (cam1, ex1) = icgvins::io::euroc::read_camera_sensor(&dir1.join("sensor.yaml")).unwrap();
    let rig = StereoRig::new(cam0.clone(), &ex0, cam1, &ex1);
    println!("baseline {:.4} m", rig.baseline_m());
    let ops = OpenCvOps::default();
    let mut names: Vec<_> = std::fs::read_dir(dir0.join("data")).unwrap().filter_map(|e| e.ok().map(|e| e.file_name())).collect();
    names.sort();
    assert_eq!(names.len(), 95);
    let cell = CellRequest { x: 0, y: 0, w: cam0.width as usize, h: cam0.height as usize, count: 200 };
    let (mut matched, mut epipolar, mut depth_change) = (Vec::new(), Vec::new(), Vec::new());
    let mut lost = (0, 0, 0, 0);
    let mut prev: Option<(_, Vec<(icgvins::vision::Vec2, f64)>)> = None;
    for n in &names {
        let load = |d: &std::path::Path| ops.prepare(&read_gray_png(&d.join("data").join(n)).unwrap()).unwrap();
        let (p0, p1) = (load(&dir0), load(&dir1));
        let corners = ops.detect(&p0, &[cell], &[], 20.0).remove(0);
        let (m, c) = match_pair(&ops, &p0, &p1, &corners, &rig, &StereoOptions::default());
        assert_eq!(c.not_tracked + c.backward_failed + c.off_epipolar + c.matched, c.points);
        lost.0 += c.not_tracked;
        lost.1 += c.backward_failed;
        lost.2 += c.off_epipolar;
        lost.3 += c.points;
        matched.push(m.len() as f64 / corners.len().max(1) as f64);
        epipolar.extend(m.iter().map(|x| x.epipolar_px));
        let with_depth: Vec<(icgvins::vision::Vec2, f64)> = m.iter().filter_map(|x| x.depth0.map(|d| (corners[x.index], d))).collect();
        // The previous pair's features tracked into this cam0 frame: where a new corner is within
        // 0.5 px of one, the two depths are of the same point.
        if let Some((pp0, pts)) = prev.take() {
            let from: Vec<_> = pts.iter().map(|p: &(icgvins::vision::Vec2, f64)| p.0).collect();
            for (t, (_, d_prev)) in ops.track(&pp0, &p0, &from, &from).iter().zip(&pts) {
                let Some(t) = t else { continue };
                if let Some((_, d)) = with_depth.iter().find(|(px, _)| (px - t).norm() < 0.5) {
                    depth_change.push((d - d_prev).abs() / d_prev);
                }
            }
        }
        prev = Some((p0, with_depth));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (m_share, m_epi, m_depth) = (median(&mut matched), median(&mut epipolar), median(&mut depth_change));
    let p95_epi = epipolar[(epipolar.len() as f64 * 0.95) as usize];
    println!(
        "stereo over 95 pairs: median {:.0} % of the corners matched; epipolar distance median {m_epi:.3} px (p95 {p95_epi:.3}); {} depths seen twice, median change {:.2} %",
        100.0 * m_share,
        depth_change.len(),
        100.0 * m_depth
    );
    let share = |n: usize| 100.0 * n as f64 / lost.3 as f64;
    println!(
        "unmatched: {:.1} % not tracked, {:.1} % back too far, {:.1} % off the epipolar line",
        share(lost.0),
        share(lost.1),
        share(lost.2)
    );
    // Measured: 52 % matched, 0.070 px (p95 0.835, the 1 px test cuts it), 2106 depths seen
    // twice with a median change of 0.04 %. The bound on the epipolar error is 0.5 px.
    assert!(m_epi <= 0.5, "median epipolar distance {m_epi} px");
    assert!(m_share >= 0.45, "median share matched {m_share}");
    assert!(depth_change.len() >= 1800, "{} depths seen twice", depth_change.len());
    assert!(m_depth <= 0.001, "median depth change between consecutive pairs {m_depth}");
}
