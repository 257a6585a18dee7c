//! Camera output of a simulated sequence: the world built for the scenario, textures loaded, and one
//! mono8 image per camera time at the IMU time of its exposure (`t_imu = t_cam + td`); with a
//! `camera1`, the pair's second image of the same world at the same instant.
use super::error::SimError;
use super::motion::Motion;
use super::noise::Noise;
use super::render::Renderer;
use super::scenario::{Camera1Spec, CameraSpec, Scenario};
use super::texture::Texture;
use super::world::World;
use crate::geometry::{quat_from_xyzw, CameraPose, Vec3};
use crate::vision::Camera;

pub struct CameraSim {
    pub spec: CameraSpec,
    pub camera: Camera,
    renderer: Renderer,
    world: World,
    noise: Noise,
    pub second: Option<SecondCamera>,
}

/// A stereo pair's second camera: its own lens, pose and sensor noise; the first camera's instants,
/// exposure and blackouts.
pub struct SecondCamera {
    pub spec: Camera1Spec,
    pub camera: Camera,
    renderer: Renderer,
    noise: Noise,
}

/// Up to this many photographs become textures.
const MAX_PHOTOS: usize = 8;
/// Mean grey level of a covered lens (dark signal).
const BLACK_LEVEL: f64 = 3.0;

fn load_textures(spec: &CameraSpec, seed: u64) -> Vec<Texture> {
    let detail: Vec<Texture> = (0..4).map(|k| Texture::procedural(256, seed.wrapping_add(100 + k))).collect();
    let Some(dir) = &spec.textures else { return detail };
    let dir = super::track::resolve(dir);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().map(|x| x == "png").unwrap_or(false)).collect())
        .unwrap_or_default();
    files.sort();
    if files.is_empty() {
        log::warn!("no PNG textures in {}; the world gets procedural textures only", dir.display());
        return detail;
    }
    let step = (files.len() / MAX_PHOTOS).max(1);
    let photos: Vec<Texture> = files
        .iter()
        .step_by(step)
        .take(MAX_PHOTOS)
        .filter_map(|f| Texture::from_png(f).map_err(|e| log::warn!("texture {e}")).ok())
        .collect();
    if photos.is_empty() {
        return detail;
    }
    photos.iter().enumerate().map(|(i, p)| p.mix(&detail[i % detail.len()], 0.3)).collect()
}

impl CameraSim {
    pub fn new(s: &Scenario, spec: &CameraSpec, motion: &dyn Motion, seed: u64) -> Result<Self, SimError> {
        let camera = Camera::pinhole_radtan(spec.resolution, &spec.intrinsic, &spec.distortion)
            .map_err(|e| SimError::Spec(format!("camera: {e}")))?;
        let textures = load_textures(spec, seed);
        let world = if s.track.as_ref().map(|t| t.format == super::track::TrackFormat::Poses).unwrap_or(false) {
            World::room(motion, textures, seed.wrapping_add(7))
        } else {
            World::along(motion, &s.world, textures, seed.wrapping_add(7))
        };
        let second = match &s.camera1 {
            Some(c1) => {
                let camera = Camera::pinhole_radtan(spec.resolution, &c1.intrinsic, &c1.distortion)
                    .map_err(|e| SimError::Spec(format!("camera1: {e}")))?;
                // Its own noise stream: cam0's images are those of the mono scenario, to the byte.
                Some(SecondCamera {
                    spec: c1.clone(),
                    renderer: Renderer::new(camera.clone()),
                    camera,
                    noise: Noise::new(seed.wrapping_add(13)),
                })
            }
            None => None,
        };
        Ok(Self {
            spec: spec.clone(),
            renderer: Renderer::new(camera.clone()),
            camera,
            world,
            noise: Noise::new(seed.wrapping_add(11)),
            second,
        })
    }

    /// The image at camera time `t_cam` (motion time; the stamp adds the sequence offset): the rendered
    /// view, or inside a blackout a black frame.
    pub fn image(&mut self, motion: &dyn Motion, t_cam: f64) -> Vec<u8> {
        let (q_bc, t_bc) = (quat_from_xyzw(&self.spec.q_b_c), Vec3::from(self.spec.t_b_c));
        let pose = self.pose_of(motion, t_cam, &q_bc, &t_bc);
        let exposure = self.exposure(motion, t_cam);
        let (t, spec) = (t_cam + self.spec.td_b_c, &self.spec);
        match exposure {
            None => black(&self.camera, spec.noise_std, &mut self.noise),
            Some(e) => self.renderer.render(&self.world, t, &pose, e, spec.noise_std, &mut self.noise),
        }
    }

    /// The stereo pair's second image at the same instant (the same exposure and blackouts); None
    /// without a `camera1`.
    pub fn image1(&mut self, motion: &dyn Motion, t_cam: f64) -> Option<Vec<u8>> {
        let exposure = self.exposure(motion, t_cam);
        let (t, noise_std) = (t_cam + self.spec.td_b_c, self.spec.noise_std);
        let pose = self.pose1(motion, t_cam)?;
        let c = self.second.as_mut()?;
        Some(match exposure {
            None => black(&c.camera, noise_std, &mut c.noise),
            Some(e) => c.renderer.render(&self.world, t, &CameraPose { q_wc: pose.0, p_wc: pose.1 }, e, noise_std, &mut c.noise),
        })
    }

    /// The exposure at `t_cam` (auto-exposure's swing), or None inside a blackout.
    fn exposure(&self, motion: &dyn Motion, t_cam: f64) -> Option<f32> {
        let t = t_cam + self.spec.td_b_c;
        let since_start = t_cam - motion.start();
        if self.spec.blackouts.iter().any(|[a, b]| since_start >= *a && since_start < *b) {
            return None;
        }
        Some((1.0 + self.spec.exposure_swing * (std::f64::consts::TAU * t / self.spec.exposure_period).sin()) as f32)
    }

    fn pose_of(&self, motion: &dyn Motion, t_cam: f64, q_bc: &crate::geometry::Quat, t_bc: &Vec3) -> CameraPose {
        let (p_wb, _, _, q_wb) = motion.state(t_cam + self.spec.td_b_c);
        CameraPose { q_wc: q_wb * q_bc, p_wc: p_wb + q_wb * t_bc }
    }

    /// The second camera's pose at camera time `t_cam` (the truth the renderer used).
    pub fn pose1(&self, motion: &dyn Motion, t_cam: f64) -> Option<(crate::geometry::Quat, Vec3)> {
        let c = self.second.as_ref()?;
        let p = self.pose_of(motion, t_cam, &quat_from_xyzw(&c.spec.q_b_c), &Vec3::from(c.spec.t_b_c));
        Some((p.q_wc, p.p_wc))
    }

    /// The camera pose at camera time `t_cam` (the truth the renderer used).
    pub fn pose(&self, motion: &dyn Motion, t_cam: f64) -> (crate::geometry::Quat, Vec3) {
        let p = self.pose_of(motion, t_cam, &quat_from_xyzw(&self.spec.q_b_c), &Vec3::from(self.spec.t_b_c));
        (p.q_wc, p.p_wc)
    }

    /// True depth (camera z) of the surface seen through normalized coordinates `uv` at `t_cam`.
    pub fn depth(&self, motion: &dyn Motion, t_cam: f64, uv: (f64, f64)) -> Option<f64> {
        let (q_wc, p_wc) = self.pose(motion, t_cam);
        let ray_c = Vec3::new(uv.0, uv.1, 1.0).normalize();
        let s = self.world.raycast(t_cam + self.spec.td_b_c, &p_wc, &(q_wc * ray_c))?;
        Some(s * ray_c.z)
    }

    pub fn quads(&self) -> usize {
        self.world.quads.len()
    }
}

/// A covered lens: dark signal and read noise only.
fn black(camera: &Camera, noise_std: f64, noise: &mut Noise) -> Vec<u8> {
    let n = (camera.width * camera.height) as usize;
    (0..n).map(|_| (BLACK_LEVEL + noise.gauss() * noise_std).round().clamp(0.0, 255.0) as u8).collect()
}
