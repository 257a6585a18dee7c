//! The 3D world along a route: textured ground tiles under the path, building facades on both sides,
//! poles and tree trunks, and moving vehicles (boxes driving along the road, which give outlier
//! tracks). Every surface is a planar quad `p0 + a du + b dv`, a, b in [0, 1].
use super::motion::Motion;
use super::noise::Noise;
use super::texture::Texture;
use crate::geometry::Vec3;

#[derive(Clone, Debug)]
pub struct Quad {
    pub p0: Vec3,
    pub du: Vec3,
    pub dv: Vec3,
    pub texture: usize,
    /// Texels per metre.
    pub scale: f64,
    /// Texture offset (texels), so tiles of one texture differ.
    pub offset: (f64, f64),
    pub gain: f32,
    /// World velocity of a moving object (zero for the static world), m/s, and the time at which it
    /// is at `p0`.
    pub velocity: Vec3,
    pub t_ref: f64,
}

impl Quad {
    pub fn at(&self, t: f64) -> Vec3 {
        self.p0 + self.velocity * (t - self.t_ref)
    }

    /// Distance along a unit ray from `o` to this quad at time `t`, if it hits it.
    pub fn hit(&self, t: f64, o: &Vec3, d: &Vec3) -> Option<f64> {
        let p0 = self.at(t);
        let pv = d.cross(&self.dv);
        let det = self.du.dot(&pv);
        if det.abs() < 1e-12 {
            return None;
        }
        let tv = o - p0;
        let a = tv.dot(&pv) / det;
        if !(0.0..=1.0).contains(&a) {
            return None;
        }
        let qv = tv.cross(&self.du);
        let b = d.dot(&qv) / det;
        if !(0.0..=1.0).contains(&b) {
            return None;
        }
        let s = self.dv.dot(&qv) / det;
        (s > 0.0).then_some(s)
    }
}

pub struct World {
    pub quads: Vec<Quad>,
    pub textures: Vec<Texture>,
}

impl World {
    /// The nearest surface along a unit ray at time `t` (exact truth for depth checks).
    pub fn raycast(&self, t: f64, o: &Vec3, d: &Vec3) -> Option<f64> {
        self.quads.iter().filter_map(|q| q.hit(t, o, d)).min_by(|a, b| a.total_cmp(b))
    }
}

#[derive(Clone, Debug, serde::Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct WorldStyle {
    /// Height of the IMU above the ground, m.
    pub imu_height: f64,
    /// Lateral distance of the facades from the road centre, m (min, max).
    pub facade_offset: (f64, f64),
    pub facade_height: (f64, f64),
    /// Poles per 100 m.
    pub poles: f64,
    /// Moving vehicles per 100 m of route.
    pub movers: f64,
    pub mover_speed: f64,
}

impl Default for WorldStyle {
    fn default() -> Self {
        Self { imu_height: 0.8, facade_offset: (8.0, 15.0), facade_height: (4.0, 20.0), poles: 5.0, movers: 3.0, mover_speed: 5.0 }
    }
}

impl World {
    /// A closed room around a free body's track (floor, ceiling, four walls), 2 m beyond it, with
    /// boxes on the floor: the Vicon-room setting of EuRoC.
    pub fn room(motion: &dyn Motion, textures: Vec<Texture>, seed: u64) -> Self {
        let mut n = Noise::new(seed);
        let (mut lo, mut hi) = (Vec3::repeat(f64::MAX), Vec3::repeat(f64::MIN));
        let mut t = motion.start();
        while t <= motion.end() {
            let (p, _, _, _) = motion.state(t);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
            t += 0.1;
        }
        let (lo, hi) = (lo - Vec3::repeat(2.0), hi + Vec3::repeat(2.0));
        let d = hi - lo;
        let nt = textures.len().max(1);
        let mut quads = Vec::new();
        let mut add = |p0: Vec3, du: Vec3, dv: Vec3, n: &mut Noise| {
            quads.push(Quad {
                p0,
                du,
                dv,
                texture: (n.uniform(0.0, nt as f64) as usize).min(nt - 1),
                scale: 150.0,
                offset: (n.uniform(0.0, 500.0), n.uniform(0.0, 500.0)),
                gain: n.uniform(0.7, 1.1) as f32,
                velocity: Vec3::zeros(),
                t_ref: 0.0,
            });
        };
        let (x, y, z) = (Vec3::new(d.x, 0.0, 0.0), Vec3::new(0.0, d.y, 0.0), Vec3::new(0.0, 0.0, d.z));
        // Tiles of at most 3 m so that a texture does not stretch over a whole wall.
        for (p0, du, dv) in [(lo, x, y), (lo + z, x, y), (lo, x, z), (lo + y, x, z), (lo, y, z), (lo + x, y, z)] {
            let (nu, nv) = ((du.norm() / 3.0).ceil() as usize, (dv.norm() / 3.0).ceil() as usize);
            for i in 0..nu {
                for j in 0..nv {
                    add(p0 + du * (i as f64 / nu as f64) + dv * (j as f64 / nv as f64), du / nu as f64, dv / nv as f64, &mut n);
                }
            }
        }
        Self { quads, textures }
    }

    pub fn along(motion: &dyn Motion, style: &WorldStyle, textures: Vec<Texture>, seed: u64) -> Self {
        let mut n = Noise::new(seed);
        let nt = textures.len().max(1);
        let mut quads = Vec::new();
        let tex = |n: &mut Noise| (n.uniform(0.0, nt as f64) as usize).min(nt - 1);
        // Route samples every 5 m.
        let mut samples = Vec::new();
        let (mut t, mut last): (f64, Option<Vec3>) = (motion.start(), None);
        while t <= motion.end() {
            let (p, v, _, _) = motion.state(t);
            if last.map(|l| (p - l).xy().norm() >= 5.0).unwrap_or(true) {
                let dir = if v.xy().norm() > 0.1 {
                    Vec3::new(v.x, v.y, 0.0).normalize()
                } else {
                    samples.last().map(|s: &(Vec3, Vec3, f64)| s.1).unwrap_or_else(Vec3::x)
                };
                samples.push((p, dir, t));
                last = Some(p);
            }
            t += 0.05;
        }
        for (i, (p, dir, ts)) in samples.iter().enumerate() {
            let side = Vec3::new(-dir.y, dir.x, 0.0);
            let ground = p + Vec3::new(0.0, 0.0, style.imu_height);
            // Ground: a 12 m wide, 6 m long tile (overlapping the next) under the path.
            // Alternate tiles sit a millimetre apart in height so that overlaps do not flicker.
            let lift = Vec3::new(0.0, 0.0, -0.001 * (i % 2) as f64);
            quads.push(Quad {
                p0: ground + lift - side * 6.0 - dir * 0.5,
                du: dir * 6.0,
                dv: side * 12.0,
                texture: tex(&mut n),
                scale: 200.0,
                offset: (n.uniform(0.0, 500.0), n.uniform(0.0, 500.0)),
                gain: 0.8,
                velocity: Vec3::zeros(),
                t_ref: 0.0,
            });
            for s in [-1.0, 1.0] {
                let off = n.uniform(style.facade_offset.0, style.facade_offset.1);
                let height = n.uniform(style.facade_height.0, style.facade_height.1);
                let base = ground + side * (s * off);
                quads.push(Quad {
                    p0: base,
                    du: dir * 5.5,
                    dv: Vec3::new(0.0, 0.0, -height),
                    texture: tex(&mut n),
                    scale: 120.0,
                    offset: (n.uniform(0.0, 500.0), n.uniform(0.0, 500.0)),
                    gain: n.uniform(0.7, 1.2) as f32,
                    velocity: Vec3::zeros(),
                    t_ref: 0.0,
                });
            }
            if n.chance(style.poles * 5.0 / 100.0) {
                let s = if n.chance(0.5) { 1.0 } else { -1.0 };
                let base = ground + side * (s * n.uniform(3.5, 6.0)) + dir * n.uniform(0.0, 5.0);
                quads.push(Quad {
                    p0: base - side * 0.15,
                    du: side * 0.3,
                    dv: Vec3::new(0.0, 0.0, -n.uniform(3.0, 6.0)),
                    texture: tex(&mut n),
                    scale: 200.0,
                    offset: (n.uniform(0.0, 500.0), 0.0),
                    gain: 0.6,
                    velocity: Vec3::zeros(),
                    t_ref: 0.0,
                });
            }
            if i % 2 == 0 && n.chance(style.movers * 10.0 / 100.0) {
                // A box car: front and side faces, driving along the road in either direction.
                let s = if n.chance(0.5) { 1.0 } else { -1.0 };
                let speed = style.mover_speed * n.uniform(0.5, 1.2) * if n.chance(0.5) { 1.0 } else { -1.0 };
                let base = ground + side * (s * n.uniform(2.5, 4.0)) + dir * n.uniform(5.0, 25.0);
                let (len, wid, hgt) = (4.2, 1.8, 1.5);
                let v = dir * speed;
                let (t0, g) = (tex(&mut n), n.uniform(0.4, 1.3) as f32);
                let up = Vec3::new(0.0, 0.0, -hgt);
                for (p0, du) in [(base, dir * len), (base + side * wid, dir * len), (base, side * wid), (base + dir * len, side * wid)] {
                    quads.push(Quad {
                        p0,
                        du,
                        dv: up,
                        texture: t0,
                        scale: 150.0,
                        offset: (n.uniform(0.0, 500.0), 0.0),
                        gain: g,
                        velocity: v,
                        t_ref: *ts,
                    });
                }
            }
        }
        Self { quads, textures }
    }
}
