//! Camera output of a simulated sequence: the world built for the scenario, textures loaded, and one
//! mono8 image per camera time at the IMU time of its exposure (`t_imu = t_cam + td`).
use super::error::SimError;
use super::motion::Motion;
use super::noise::Noise;
use super::render::Renderer;
use super::scenario::{CameraSpec, Scenario};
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
        Ok(Self { spec: spec.clone(), renderer: Renderer::new(camera.clone()), camera, world, noise: Noise::new(seed.wrapping_add(11)) })
    }

    /// The image at camera time `t_cam` (motion time; the stamp adds the sequence offset): the rendered
    /// view, or inside a blackout a black frame.
    pub fn image(&mut self, motion: &dyn Motion, t_cam: f64) -> Vec<u8> {
        let t = t_cam + self.spec.td_b_c;
        let since_start = t_cam - motion.start();
        if self.spec.blackouts.iter().any(|[a, b]| since_start >= *a && since_start < *b) {
            // Dark signal and read noise only.
            let n = (self.camera.width * self.camera.height) as usize;
            return (0..n).map(|_| (BLACK_LEVEL + self.noise.gauss() * self.spec.noise_std).round().clamp(0.0, 255.0) as u8).collect();
        }
        let (q_wc, p_wc) = self.pose(motion, t_cam);
        let exposure = 1.0 + self.spec.exposure_swing * (std::f64::consts::TAU * t / self.spec.exposure_period).sin();
        self.renderer.render(&self.world, t, &CameraPose { q_wc, p_wc }, exposure as f32, self.spec.noise_std, &mut self.noise)
    }

    /// The camera pose at camera time `t_cam` (the truth the renderer used).
    pub fn pose(&self, motion: &dyn Motion, t_cam: f64) -> (crate::geometry::Quat, Vec3) {
        let (p_wb, _, _, q_wb) = motion.state(t_cam + self.spec.td_b_c);
        let q_bc = quat_from_xyzw(&self.spec.q_b_c);
        (q_wb * q_bc, p_wb + q_wb * Vec3::from(self.spec.t_b_c))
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
