//! ROS 1 wire format (little endian) of the messages the system exchanges, without a ROS install:
//! `sensor_msgs/Imu`, `NavSatFix`, `Image`, `CompressedImage`, with their md5 sums and full
//! definitions (as genmsg computes them from Debian's .msg files; checked against them in tests).

pub struct MsgType {
    pub name: &'static str,
    pub md5: &'static str,
    pub definition: &'static str,
}

pub const IMU: MsgType =
    MsgType { name: "sensor_msgs/Imu", md5: "6a62c6daae103f4ff57a132d6f95cec2", definition: include_str!("msg_defs/sensor_msgs_Imu.txt") };
pub const NAVSATFIX: MsgType = MsgType {
    name: "sensor_msgs/NavSatFix",
    md5: "2d3a8cd499b9b4a0249fb98fd05cfa48",
    definition: include_str!("msg_defs/sensor_msgs_NavSatFix.txt"),
};
pub const IMAGE: MsgType = MsgType {
    name: "sensor_msgs/Image",
    md5: "060021388200f6f0f447d0fcd9c64743",
    definition: include_str!("msg_defs/sensor_msgs_Image.txt"),
};
pub const COMPRESSED_IMAGE: MsgType = MsgType {
    name: "sensor_msgs/CompressedImage",
    md5: "8f7a12909da2c9d3332d540a0977563f",
    definition: include_str!("msg_defs/sensor_msgs_CompressedImage.txt"),
};

/// ROS time from seconds (rounded to the nanosecond).
pub fn to_ros_time(t: f64) -> (u32, u32) {
    let mut sec = t.floor();
    let mut nsec = ((t - sec) * 1e9).round();
    if nsec >= 1e9 {
        sec += 1.0;
        nsec -= 1e9;
    }
    (sec.clamp(0.0, u32::MAX as f64) as u32, nsec as u32)
}

pub fn from_ros_time(sec: u32, nsec: u32) -> f64 {
    crate::time::from_sec_nsec(sec.into(), nsec.into())
}

#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub seq: u32,
    pub stamp: f64,
    pub frame_id: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    pub header: Header,
    /// x y z w
    pub orientation: [f64; 4],
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: [f64; 3],
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: [f64; 3],
    pub linear_acceleration_covariance: [f64; 9],
}

#[derive(Clone, Debug, PartialEq)]
pub struct NavSatFix {
    pub header: Header,
    pub status: i8,
    pub service: u16,
    pub latitude: f64,
    pub longitude: f64,
    pub altitude: f64,
    pub position_covariance: [f64; 9],
    pub position_covariance_type: u8,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}

impl Image {
    /// A mono8 image of `width` x `height` pixels, rows packed.
    pub fn mono8(seq: u32, stamp: f64, frame_id: &str, width: u32, height: u32, data: Vec<u8>) -> Self {
        Image {
            header: Header { seq, stamp, frame_id: frame_id.into() },
            height,
            width,
            encoding: "mono8".into(),
            is_bigendian: 0,
            step: width,
            data,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

/// Appends ROS 1 serialized fields.
#[derive(Default)]
pub struct Ser(pub Vec<u8>);

impl Ser {
    pub fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    pub fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        v.iter().for_each(|x| self.f64(*x));
    }
    pub fn bytes(&mut self, v: &[u8]) {
        self.u32(v.len() as u32);
        self.0.extend_from_slice(v);
    }
    pub fn header(&mut self, h: &Header) {
        let (s, ns) = to_ros_time(h.stamp);
        self.u32(h.seq);
        self.u32(s);
        self.u32(ns);
        self.bytes(h.frame_id.as_bytes());
    }
}

/// Reads ROS 1 serialized fields; every read checks the length (a corrupt message is an error).
pub struct De<'a> {
    data: &'a [u8],
    pos: usize,
}

pub type DeResult<T> = Result<T, String>;

impl<'a> De<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    fn take(&mut self, n: usize) -> DeResult<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|e| *e <= self.data.len())
            .ok_or_else(|| format!("message truncated at byte {} (needs {n} more)", self.pos))?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    pub fn u8(&mut self) -> DeResult<u8> {
        Ok(self.take(1)?[0])
    }
    pub fn u16(&mut self) -> DeResult<u16> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    pub fn u32(&mut self) -> DeResult<u32> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    pub fn f64(&mut self) -> DeResult<f64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    pub fn f64s<const N: usize>(&mut self) -> DeResult<[f64; N]> {
        let mut out = [0.0; N];
        for v in out.iter_mut() {
            *v = self.f64()?;
        }
        Ok(out)
    }
    pub fn bytes(&mut self) -> DeResult<Vec<u8>> {
        let n = self.u32()? as usize;
        Ok(self.take(n)?.to_vec())
    }
    pub fn string(&mut self) -> DeResult<String> {
        String::from_utf8(self.bytes()?).map_err(|_| "string is not UTF-8".to_string())
    }
    pub fn header(&mut self) -> DeResult<Header> {
        let seq = self.u32()?;
        let (s, ns) = (self.u32()?, self.u32()?);
        Ok(Header { seq, stamp: from_ros_time(s, ns), frame_id: self.string()? })
    }
}

impl Imu {
    /// A message carrying only rates (no orientation: its covariance -1, as REP 145 says; the rate
    /// covariances unknown, 0), frame `imu`: what the simulator and the dataset converters write.
    pub fn rates(seq: u32, stamp: f64, gyro: [f64; 3], accel: [f64; 3]) -> Self {
        Imu {
            header: Header { seq, stamp, frame_id: "imu".into() },
            orientation: [0.0, 0.0, 0.0, 1.0],
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            angular_velocity: gyro,
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: accel,
            linear_acceleration_covariance: [0.0; 9],
        }
    }

    pub fn serialize(&self) -> Vec<u8> {
        let mut s = Ser::default();
        s.header(&self.header);
        s.f64s(&self.orientation);
        s.f64s(&self.orientation_covariance);
        s.f64s(&self.angular_velocity);
        s.f64s(&self.angular_velocity_covariance);
        s.f64s(&self.linear_acceleration);
        s.f64s(&self.linear_acceleration_covariance);
        s.0
    }
    pub fn deserialize(data: &[u8]) -> DeResult<Self> {
        let mut d = De::new(data);
        Ok(Self {
            header: d.header()?,
            orientation: d.f64s()?,
            orientation_covariance: d.f64s()?,
            angular_velocity: d.f64s()?,
            angular_velocity_covariance: d.f64s()?,
            linear_acceleration: d.f64s()?,
            linear_acceleration_covariance: d.f64s()?,
        })
    }
}

impl NavSatFix {
    pub fn serialize(&self) -> Vec<u8> {
        let mut s = Ser::default();
        s.header(&self.header);
        s.u8(self.status as u8);
        s.u16(self.service);
        s.f64(self.latitude);
        s.f64(self.longitude);
        s.f64(self.altitude);
        s.f64s(&self.position_covariance);
        s.u8(self.position_covariance_type);
        s.0
    }
    pub fn deserialize(data: &[u8]) -> DeResult<Self> {
        let mut d = De::new(data);
        Ok(Self {
            header: d.header()?,
            status: d.u8()? as i8,
            service: d.u16()?,
            latitude: d.f64()?,
            longitude: d.f64()?,
            altitude: d.f64()?,
            position_covariance: d.f64s()?,
            position_covariance_type: d.u8()?,
        })
    }
}

impl Image {
    pub fn serialize(&self) -> Vec<u8> {
        let mut s = Ser::default();
        s.header(&self.header);
        s.u32(self.height);
        s.u32(self.width);
        s.bytes(self.encoding.as_bytes());
        s.u8(self.is_bigendian);
        s.u32(self.step);
        s.bytes(&self.data);
        s.0
    }
    pub fn deserialize(data: &[u8]) -> DeResult<Self> {
        let mut d = De::new(data);
        Ok(Self {
            header: d.header()?,
            height: d.u32()?,
            width: d.u32()?,
            encoding: d.string()?,
            is_bigendian: d.u8()?,
            step: d.u32()?,
            data: d.bytes()?,
        })
    }
}

impl CompressedImage {
    pub fn serialize(&self) -> Vec<u8> {
        let mut s = Ser::default();
        s.header(&self.header);
        s.bytes(self.format.as_bytes());
        s.bytes(&self.data);
        s.0
    }
    pub fn deserialize(data: &[u8]) -> DeResult<Self> {
        let mut d = De::new(data);
        Ok(Self { header: d.header()?, format: d.string()?, data: d.bytes()? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_truncation_is_an_error() {
        let h = Header { seq: 3, stamp: 1_403_715_273.262_143, frame_id: "imu".into() };
        let imu = Imu {
            header: h.clone(),
            orientation: [0.0, 0.0, 0.0, 1.0],
            orientation_covariance: [-1.0; 9],
            angular_velocity: [0.1, 0.2, 0.3],
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: [0.0, 0.0, 9.8],
            linear_acceleration_covariance: [0.0; 9],
        };
        let b = imu.serialize();
        assert_eq!(b.len(), 4 + 8 + 4 + 3 + 8 * (4 + 9 + 3 + 9 + 3 + 9));
        let back = Imu::deserialize(&b).unwrap();
        assert!((back.header.stamp - h.stamp).abs() < 1e-9);
        assert_eq!(back.angular_velocity, imu.angular_velocity);
        assert!(Imu::deserialize(&b[..b.len() - 1]).is_err());
        let fix = NavSatFix {
            header: h,
            status: 2,
            service: 1,
            latitude: 30.5,
            longitude: 114.3,
            altitude: 20.0,
            position_covariance: [0.0004, 0.0, 0.0, 0.0, 0.0004, 0.0, 0.0, 0.0, 0.0016],
            position_covariance_type: 2,
        };
        assert_eq!(NavSatFix::deserialize(&fix.serialize()).unwrap().latitude, 30.5);
        assert_eq!(to_ros_time(5.9999999999), (6, 0));
    }
}
