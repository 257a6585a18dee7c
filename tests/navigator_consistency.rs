//! INS-generated truth: an IMU sequence propagated by the INS gives exact states; fed the same IMU and
//! fixes at the true antenna positions, the whole estimator (initialization, window, marginalization,
//! feedback) must reproduce them. Catches any inconsistency between mechanization, preintegration,
//! factors and marginalization (an overconfident or lossy prior shows as a drifting heading).
use icgvins::anomaly::{Anomalies, AnomalyKind};
use icgvins::config::{Config, Mode};
use icgvins::estimator::navigator::Navigator;
use icgvins::estimator::options::VisualOptions;
use icgvins::estimator::output::NavEvent;
use icgvins::estimator::state::Node;
use icgvins::frontend::tracker::{FrameOutput, FrameStats};
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::geometry::Extrinsic;
use icgvins::geometry::{Quat, Vec3};
use icgvins::imu::ins::{EarthModel, Ins, NavState};
use icgvins::imu::ImuSample;
use icgvins::measurements::FrameKind;
use icgvins::measurements::GeodeticFix;

/// The truth's world origin; without it the first fix (the antenna, not the IMU) would be the origin.
const ORIGIN: &str = "origin: [30.5, 114.3, 20.0]";

struct Run {
    max_p: f64,
    max_att: f64,
    nodes: Vec<Node>,
    gnss_used: usize,
    time_jumps: u64,
}

/// `live`: each optimization's outcome applied as soon as the optimizer thread has it (real time),
/// instead of at the next node (the deterministic replay). `frame_lead`: a keyframe (without
/// features) this long before every fix, as a camera on a slightly different clock gives.
/// `damaged_fix`: at 20 s, a fix stamped 1e6 s ahead comes before the real one.
fn run(heading: &str, lever: [f64; 3], live: bool, frame_lead: Option<f64>, damaged_fix: bool) -> Run {
    let frame = LocalFrame::new(Geodetic::from_degrees(30.5, 114.3, 20.0));
    let earth = EarthModel::new(frame.clone(), true);
    let s0 = NavState {
        t: 0.0,
        p_wb: Vec3::zeros(),
        q_wb: Quat::from_euler_angles(0.01, -0.02, 0.8),
        v_wb: Vec3::zeros(),
        bg: Vec3::zeros(),
        ba: Vec3::zeros(),
    };
    let mut truth = Ins::new(earth.clone(), s0);
    let dt = 0.005;
    let (mut imu, mut states) = (Vec::new(), Vec::new());
    for k in 1..=(60.0 / dt) as usize {
        let t = k as f64 * dt;
        // At rest for 5 s, then driving with turns and sideways accelerations.
        let (w_b, a_b) = if t < 5.0 {
            (Vec3::zeros(), Vec3::zeros())
        } else {
            (
                Vec3::new(0.0, 0.01 * (0.7 * t).sin(), 0.1 * (0.3 * t).sin()),
                Vec3::new(0.5 * (0.2 * t).cos(), 0.2 * (0.5 * t).sin(), 0.05 * t.sin()),
            )
        };
        let st = truth.state;
        let w_ie = earth.earth_rate();
        let f = a_b - st.q_wb.inverse() * (earth.gravity(&st.p_wb) - 2.0 * w_ie.cross(&st.v_wb));
        let s = ImuSample::new(t, dt, (w_b + st.q_wb.inverse() * w_ie) * dt, f * dt);
        truth.propagate(&s);
        imu.push(s);
        states.push(truth.state);
    }
    let yaml = format!(
        "imudatarate: 200\nimumodel: {{arw: 0.05, vrw: 0.05, gbstd: 5, abstd: 500, corrtime: 1}}\nantlever: [{}, {}, {}]\n{ORIGIN}\noptimize_windows_size: 10\ninit: {{heading: {heading}}}\n",
        lever[0], lever[1], lever[2]
    );
    let cfg = Config::from_yaml(&yaml).unwrap();
    let mut opts = cfg.estimator_options(Mode::Gins, live).unwrap();
    if frame_lead.is_some() {
        opts.visual = Some(VisualOptions {
            map: cfg.visual_map_config(500.0),
            extrinsic: Extrinsic { q_bc: Quat::identity(), t_bc: Vec3::zeros() },
            td_s: 0.0,
        });
    }
    let mut nav = Navigator::new(opts, Anomalies::quiet());
    let mut nodes = Vec::new();
    let lever = Vec3::from(lever);
    let (mut max_p, mut max_att) = (0.0f64, 0.0f64);
    for (k, (s, st)) in imu.iter().zip(&states).enumerate() {
        // 10 Hz fixes at sample times, 2 cm std but exact.
        let fix_here = (k + 1) % 20 == 0;
        if fix_here {
            let ant = st.p_wb + st.q_wb * lever;
            if damaged_fix && k + 1 == 4000 {
                nav.feed_gnss(&GeodeticFix { t: st.t + 1e6, pos: frame.to_geodetic(&ant), std_ned: Vec3::repeat(0.02) });
            }
            nav.feed_gnss(&GeodeticFix { t: st.t, pos: frame.to_geodetic(&ant), std_ned: Vec3::repeat(0.02) });
        }
        match frame_lead.filter(|_| fix_here) {
            Some(lead) => {
                // As the camera side does: the INS is brought to the image time for the frame.
                let t_f = st.t - lead;
                nav.feed_imu_head(&s.head(t_f));
                let out = FrameOutput {
                    t: t_f,
                    kind: FrameKind::Keyframe,
                    keyframe: Some(k as u64),
                    pose: None,
                    observations: Vec::new(),
                    new_landmarks: Vec::new(),
                    stats: FrameStats::default(),
                };
                assert!(nav.add_frame(&out), "frame at {t_f} dropped");
                nav.feed_imu(&s.tail(t_f));
            }
            None => nav.feed_imu(s),
        }
        let states: Vec<_> = nav
            .drain_events()
            .filter_map(|e| match e {
                NavEvent::State(s) => Some(s),
                NavEvent::Final(n) => {
                    nodes.push(n);
                    None
                }
                _ => None,
            })
            .collect();
        for e in states {
            // The heading converges as the turns make it observable; judge the last 10 s.
            if e.t > 50.0 {
                max_p = max_p.max((e.p_wb - st.p_wb).norm());
                max_att = max_att.max(e.q_wb.angle_to(&st.q_wb).to_degrees());
            }
        }
    }
    assert!(nav.initialized(), "initialization: {}", nav.init_status());
    nav.finish();
    nodes.extend(nav.drain_events().filter_map(|e| if let NavEvent::Final(n) = e { Some(n) } else { None }));
    Run { max_p, max_att, nodes, gnss_used: nav.stats().gnss_used, time_jumps: nav.anomalies().count(AnomalyKind::GnssTimeJump) }
}

/// The largest errors over the last 10 s the tests allow, (m, deg). Measured over 7 runs, on a machine
/// loaded by another test run, a simulation and (4 of them) two busy loops: replayed 4.2e-5-6.1e-5 m
/// and 3.4e-4-6.1e-4 deg, the same in every run; live 2.8e-4-3.5e-4 m and 4.4e-4-6.0e-4 deg, which vary
/// with when each solve's outcome comes back (the INS runs on from an older correction meanwhile).
fn bounds(live: bool) -> (f64, f64) {
    if live {
        (6e-4, 1e-3)
    } else {
        (1e-4, 1e-3)
    }
}

#[test]
fn estimator_reproduces_ins_generated_truth() {
    for (heading, lever, live) in [
        ("velocity", [0.0, 0.0, 0.0], false),
        ("velocity", [0.3, -0.2, -0.5], false),
        ("alignment", [0.0, 0.0, 0.0], false),
        ("alignment", [0.3, -0.2, -0.5], false),
        ("velocity", [0.3, -0.2, -0.5], true),
    ] {
        let Run { max_p: p, max_att: att, .. } = run(heading, lever, live, None, false);
        println!("{heading} (live {live}): max position error {p:.2e} m, attitude {att:.2e} deg over the last 10 s");
        let (max_p, max_att) = bounds(live);
        assert!(p < max_p, "{heading} (live {live}): position error {p} m");
        assert!(att < max_att, "{heading} (live {live}): attitude error {att} deg");
    }
}

/// A camera 8 ms ahead of a 10 Hz receiver: every fix joins the node of the keyframe just before it,
/// moved back by the antenna's motion (a lever arm on a turning vehicle at a few m/s: centimetres,
/// so a wrong shift would show), instead of making a node of its own 8 ms later.
#[test]
fn a_fix_just_after_a_keyframe_joins_its_node() {
    let r = run("velocity", [0.3, -0.2, -0.5], false, Some(0.008), false);
    let joined = r.nodes.iter().filter(|n| n.gnss.is_some() && n.visual.is_some()).count();
    // After the initialization (its batch has nodes of its own at the start of the motion).
    let closest = r.nodes.windows(2).filter(|w| w[0].t > 11.0).map(|w| w[1].t - w[0].t).fold(f64::INFINITY, f64::min);
    println!(
        "{} nodes, {joined} with a fix and a frame, closest {closest:.4} s apart; max position error {:.2e} m, attitude {:.2e} deg",
        r.nodes.len(),
        r.max_p,
        r.max_att
    );
    assert!(joined > 400, "only {joined} fixes joined a keyframe's node");
    assert!(closest > 0.01, "nodes {closest} s apart");
    // Measured 4.97e-5 m / 4.8e-4 deg: the replay's bounds.
    let (max_p, max_att) = bounds(false);
    assert!(r.max_p < max_p && r.max_att < max_att, "error {} m / {} deg", r.max_p, r.max_att);
}

/// Live, fixes come as they arrive: one stamped far ahead (a damaged message) is skipped and counted,
/// not queued in front of every later fix (which would then all look like time going backwards).
#[test]
fn a_fix_stamped_far_ahead_does_not_hold_back_the_others() {
    let clean = run("velocity", [0.3, -0.2, -0.5], true, None, false);
    let r = run("velocity", [0.3, -0.2, -0.5], true, None, true);
    println!(
        "fixes used: {} clean, {} with the damaged one; {} counted; max position error {:.2e} m, attitude {:.2e} deg",
        clean.gnss_used, r.gnss_used, r.time_jumps, r.max_p, r.max_att
    );
    assert_eq!(r.time_jumps, 1);
    assert_eq!(r.gnss_used, clean.gnss_used, "every real fix is still used");
    let (max_p, max_att) = bounds(true);
    assert!(r.max_p < max_p && r.max_att < max_att, "error {} m / {} deg", r.max_p, r.max_att);
}
