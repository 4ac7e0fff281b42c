//! ROS 2 messages in CDR (little-endian, XCDR1 as rosbag2 writes it) for the
//! MCAP channels that Foxglove and rerun's MCAP importer decode natively:
//! `sensor_msgs/msg/Imu` and `sensor_msgs/msg/MagneticField`.
//!
//! The encoding is small enough to write by hand: a 4-byte encapsulation
//! header (`00 01 00 00`, CDR little-endian), then every field in order, each
//! primitive aligned to its own size counted from the end of the header;
//! strings are a `u32` length (including the terminating NUL), the bytes and a
//! NUL; fixed arrays (`float64[9]`) have no length. The decoders exist for the
//! tests and for anyone checking a file.

/// `ros2msg` schema text of `sensor_msgs/msg/Imu` with its dependencies, as
/// rosbag2 stores it in the MCAP schema record.
pub const IMU_SCHEMA: &str = "\
std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance

================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id

================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec

================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1

================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
";

/// `ros2msg` schema text of `sensor_msgs/msg/MagneticField`.
pub const MAGNETIC_FIELD_SCHEMA: &str = "\
std_msgs/Header header
geometry_msgs/Vector3 magnetic_field
float64[9] magnetic_field_covariance

================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id

================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec

================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
";

/// A ROS time stamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Stamp {
    /// From seconds (clamped to the `i32` range; NaN gives zero).
    pub fn from_secs(t: f64) -> Stamp {
        if !t.is_finite() {
            return Stamp::default();
        }
        let sec = t.floor().clamp(f64::from(i32::MIN), f64::from(i32::MAX));
        let nanosec = ((t - sec) * 1e9).round().clamp(0.0, 999_999_999.0) as u32;
        Stamp { sec: sec as i32, nanosec }
    }

    /// As seconds.
    pub fn secs(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// The fields of `sensor_msgs/msg/Imu` (covariances all zero: "unknown").
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Imu {
    /// Header time stamp.
    pub stamp: Stamp,
    /// Header frame.
    pub frame_id: String,
    /// Orientation quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Angular velocity, rad/s.
    pub angular_velocity: [f64; 3],
    /// Linear acceleration (specific force), m/s².
    pub linear_acceleration: [f64; 3],
}

/// The fields of `sensor_msgs/msg/MagneticField` (covariance zero).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MagneticField {
    /// Header time stamp.
    pub stamp: Stamp,
    /// Header frame.
    pub frame_id: String,
    /// Magnetic field, tesla.
    pub magnetic_field: [f64; 3],
}

/// Little-endian CDR writer into a reused buffer.
struct Writer<'a> {
    out: &'a mut Vec<u8>,
}

impl<'a> Writer<'a> {
    fn new(out: &'a mut Vec<u8>) -> Self {
        out.clear();
        out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        Writer { out }
    }
    fn align(&mut self, n: usize) {
        while (self.out.len() - 4) % n != 0 {
            self.out.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        // lengths beyond u32 cannot occur for our frame ids
        self.u32(u32::try_from(s.len() + 1).unwrap_or(u32::MAX));
        self.out.extend_from_slice(s.as_bytes());
        self.out.push(0);
    }
    fn header(&mut self, stamp: Stamp, frame_id: &str) {
        self.i32(stamp.sec);
        self.u32(stamp.nanosec);
        self.string(frame_id);
    }
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.f64(*x);
        }
    }
}

/// Encode an `Imu` into `out` (cleared first).
pub fn encode_imu(m: &Imu, out: &mut Vec<u8>) {
    let mut w = Writer::new(out);
    w.header(m.stamp, &m.frame_id);
    w.f64s(&m.orientation);
    w.f64s(&[0.0; 9]);
    w.f64s(&m.angular_velocity);
    w.f64s(&[0.0; 9]);
    w.f64s(&m.linear_acceleration);
    w.f64s(&[0.0; 9]);
}

/// Encode a `MagneticField` into `out` (cleared first).
pub fn encode_magnetic_field(m: &MagneticField, out: &mut Vec<u8>) {
    let mut w = Writer::new(out);
    w.header(m.stamp, &m.frame_id);
    w.f64s(&m.magnetic_field);
    w.f64s(&[0.0; 9]);
}

/// Error decoding a CDR message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// Not little-endian plain CDR.
    #[error("unsupported CDR encapsulation {0:02x?}")]
    Encapsulation([u8; 4]),
    /// The message ended early.
    #[error("CDR message ends at byte {0}")]
    Short(usize),
    /// A string is not UTF-8 or not NUL-terminated.
    #[error("bad CDR string")]
    BadString,
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        let head: [u8; 4] = buf.get(..4).and_then(|h| h.try_into().ok()).ok_or(CdrError::Short(buf.len()))?;
        if head != [0x00, 0x01, 0x00, 0x00] {
            return Err(CdrError::Encapsulation(head));
        }
        Ok(Reader { buf, pos: 4 })
    }
    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        while (self.pos - 4) % N != 0 {
            self.pos += 1;
        }
        let b = self.buf.get(self.pos..self.pos + N).ok_or(CdrError::Short(self.buf.len()))?;
        self.pos += N;
        b.try_into().map_err(|_| CdrError::Short(self.buf.len()))
    }
    fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take::<8>()?))
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f64()?;
        }
        Ok(v)
    }
    fn header(&mut self) -> Result<(Stamp, String), CdrError> {
        let sec = i32::from_le_bytes(self.take::<4>()?);
        let nanosec = u32::from_le_bytes(self.take::<4>()?);
        let len = u32::from_le_bytes(self.take::<4>()?) as usize;
        let bytes = self.buf.get(self.pos..self.pos + len).ok_or(CdrError::Short(self.buf.len()))?;
        self.pos += len;
        let text = bytes.strip_suffix(&[0]).ok_or(CdrError::BadString)?;
        let frame = std::str::from_utf8(text).map_err(|_| CdrError::BadString)?.to_string();
        Ok((Stamp { sec, nanosec }, frame))
    }
}

/// Decode an `Imu` (covariances are skipped).
pub fn decode_imu(buf: &[u8]) -> Result<Imu, CdrError> {
    let mut r = Reader::new(buf)?;
    let (stamp, frame_id) = r.header()?;
    let orientation = r.f64s::<4>()?;
    r.f64s::<9>()?;
    let angular_velocity = r.f64s::<3>()?;
    r.f64s::<9>()?;
    let linear_acceleration = r.f64s::<3>()?;
    r.f64s::<9>()?;
    Ok(Imu { stamp, frame_id, orientation, angular_velocity, linear_acceleration })
}

/// Decode a `MagneticField`.
pub fn decode_magnetic_field(buf: &[u8]) -> Result<MagneticField, CdrError> {
    let mut r = Reader::new(buf)?;
    let (stamp, frame_id) = r.header()?;
    let magnetic_field = r.f64s::<3>()?;
    r.f64s::<9>()?;
    Ok(MagneticField { stamp, frame_id, magnetic_field })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imu_layout_matches_ros2() {
        let m = Imu {
            stamp: Stamp { sec: 1, nanosec: 2 },
            frame_id: "imu".into(),
            orientation: [0.0, 0.0, 0.0, 1.0],
            angular_velocity: [0.1, 0.2, 0.3],
            linear_acceleration: [0.0, 0.0, 9.8],
        };
        let mut buf = Vec::new();
        encode_imu(&m, &mut buf);
        // header 4 + stamp 8 + string 4+4 ("imu\0") = 20 = 16 payload bytes: f64s start aligned at 16
        assert_eq!(&buf[..4], &[0, 1, 0, 0]);
        assert_eq!(&buf[4..8], &1i32.to_le_bytes());
        assert_eq!(&buf[12..16], &4u32.to_le_bytes());
        assert_eq!(&buf[16..20], b"imu\0");
        assert_eq!(&buf[20..28], &0.0f64.to_le_bytes());
        assert_eq!(buf.len(), 20 + 8 * (4 + 9 + 3 + 9 + 3 + 9));
        assert_eq!(decode_imu(&buf).unwrap(), m);
        // a frame id whose end is not 8-aligned gets padding before the first f64
        let m2 = Imu { frame_id: "imu_link".into(), ..m };
        encode_imu(&m2, &mut buf);
        assert_eq!(buf.len(), 4 + 8 + 4 + 9 + 3 + 8 * 37);
        assert_eq!(decode_imu(&buf).unwrap(), m2);
        assert!(decode_imu(&buf[..40]).is_err());
        assert_eq!(decode_imu(&[1, 0, 0, 0, 0]), Err(CdrError::Encapsulation([1, 0, 0, 0])));
    }

    #[test]
    fn magnetic_field_round_trip_and_stamps() {
        let m = MagneticField {
            stamp: Stamp::from_secs(12.25),
            frame_id: "imu".into(),
            magnetic_field: [2e-5, 0.0, -4e-5],
        };
        assert_eq!(m.stamp, Stamp { sec: 12, nanosec: 250_000_000 });
        let mut buf = Vec::new();
        encode_magnetic_field(&m, &mut buf);
        assert_eq!(decode_magnetic_field(&buf).unwrap(), m);
        assert_eq!(Stamp::from_secs(-0.5), Stamp { sec: -1, nanosec: 500_000_000 });
        assert_eq!(Stamp::from_secs(f64::NAN), Stamp::default());
        assert!((Stamp::from_secs(3.000_000_001).secs() - 3.000_000_001).abs() < 1e-12);
    }
}
