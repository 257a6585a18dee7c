//! The renderer is geometrically exact, so OpenCV's Shi-Tomasi + pyramidal LK on consecutive rendered
//! `robot` frames must track most corners and agree with the flow that the truth poses and the true
//! scene depth (ray-cast in the simulated world) predict.
use icgvins::frontend::grid::{select, Grid};
use icgvins::sim::camera_sim::CameraSim;
use icgvins::sim::scenario::Scenario;
use icgvins::vision::ops::ImageOps;
use icgvins::vision::{GrayImage, OpenCvOps};

mod common;

#[test]
fn klt_on_rendered_frames_agrees_with_the_true_flow() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let s = Scenario::builtin("robot").unwrap();
    let motion = s.motion(Some(60.0)).unwrap();
    let spec = s.camera.clone().unwrap();
    let mut cam = CameraSim::new(&s, &spec, motion.as_ref(), 1).unwrap();
    let ops = OpenCvOps::default();
    let (w, h) = (cam.camera.width as usize, cam.camera.height as usize);
    let grid = Grid::new(w, h, 200);
    let dt = 1.0 / spec.rate_hz;
    // 45 s is on the speed bumps (pitching, ~50 px of flow): plain LK loses more there, which is what
    // the INS aiding of the front end is for; the flow it does find must still be right.
    for (t, on_bumps) in [(15.0, false), (28.0, false), (45.0, true), (52.0, false), (58.0, false)] {
        let img0 = GrayImage::new(w, h, cam.image(motion.as_ref(), t)).unwrap();
        let img1 = GrayImage::new(w, h, cam.image(motion.as_ref(), t + dt)).unwrap();
        let (p0, p1) = (ops.prepare(&img0).unwrap(), ops.prepare(&img1).unwrap());
        let reqs = grid.requests(&[], 120);
        let cells: Vec<_> = reqs.iter().map(|r| r.1).collect();
        let lacks: Vec<usize> = reqs.iter().map(|r| r.2).collect();
        let corners = select(&ops.detect(&p0, &cells, &[], 30.0), &lacks, 120);
        assert!(corners.len() >= 110, "t={t}: only {} corners", corners.len());
        // Plain LK (no prediction): the renderer, not the aiding, is under test.
        let fwd = ops.track(&p0, &p1, &corners, &corners);
        let (q0, c0) = cam.pose(motion.as_ref(), t);
        let (q1, c1) = cam.pose(motion.as_ref(), t + dt);
        let mut tracked = 0;
        let mut flow_err = Vec::new();
        for (i, f) in fwd.iter().enumerate() {
            let Some(x1) = f else { continue };
            let back = ops.track(&p1, &p0, &[*x1], &[corners[i]]);
            let Some(Some(x0)) = back.first() else { continue };
            if (x0 - corners[i]).norm() >= 0.5 {
                continue;
            }
            tracked += 1;
            let r = cam.camera.ray(&corners[i]).unwrap();
            let uv = (r.x / r.z, r.y / r.z);
            let Some(depth) = cam.depth(motion.as_ref(), t, uv) else { continue };
            let p_w = q0 * (nalgebra::Vector3::new(uv.0, uv.1, 1.0) * depth) + c0;
            let Some(truth) = cam.camera.project(&(q1.inverse() * (p_w - c1))) else { continue };
            flow_err.push((x1 - truth).norm());
        }
        flow_err.sort_by(|a, b| a.total_cmp(b));
        let median = flow_err[flow_err.len() / 2];
        let mean_flow: f64 = corners.iter().zip(&fwd).filter_map(|(c, f)| f.map(|f| (f - c).norm())).sum::<f64>() / tracked.max(1) as f64;
        println!("t={t}: {} corners, {tracked} tracked with FB < 0.5 px, mean flow {mean_flow:.2} px, flow vs truth median {median:.3} px, p90 {:.3} px", corners.len(), flow_err[flow_err.len() * 9 / 10]);
        assert!(on_bumps || tracked >= 100, "t={t}: {tracked} of {} tracked", corners.len());
        assert!(median < 0.5, "t={t}: median flow error {median} px");
    }
}
