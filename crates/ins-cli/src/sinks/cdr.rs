//! ROS 2 messages in CDR (little-endian, XCDR1 as rosbag2 writes it) for the
//! MCAP channels that Foxglove and rerun's MCAP importer decode natively:
//! `sensor_msgs/msg/Imu` and `sensor_msgs/msg/MagneticField`.
//!
//! The encoding (header, alignment, primitives) is [`ins_serial::cdr`]'s, the
//! one `/ins/input` uses too; here are the message layouts. The decoders exist
//! for the tests and for anyone checking a file.

pub use ins_serial::cdr::CdrError;
use ins_serial::cdr::{CdrReader, CdrWriter};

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

    /// From nanoseconds (an MCAP log time; seconds clamped to the `i32` range).
    pub fn from_nanos(ns: u64) -> Stamp {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Stamp { sec, nanosec: (ns % 1_000_000_000) as u32 }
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

/// The `std_msgs/Header` fields.
fn write_header(w: &mut CdrWriter<'_>, stamp: Stamp, frame_id: &str) {
    w.i32(stamp.sec);
    w.u32(stamp.nanosec);
    w.string(frame_id);
}

/// The `std_msgs/Header` fields.
fn read_header(r: &mut CdrReader<'_>) -> Result<(Stamp, String), CdrError> {
    let (sec, nanosec) = (r.i32()?, r.u32()?);
    Ok((Stamp { sec, nanosec }, r.string()?))
}

/// Encode an `Imu` into `out` (cleared first).
pub fn encode_imu(m: &Imu, out: &mut Vec<u8>) {
    let mut w = CdrWriter::new(out);
    write_header(&mut w, m.stamp, &m.frame_id);
    w.f64s(&m.orientation);
    w.f64s(&[0.0; 9]);
    w.f64s(&m.angular_velocity);
    w.f64s(&[0.0; 9]);
    w.f64s(&m.linear_acceleration);
    w.f64s(&[0.0; 9]);
}

/// Encode a `MagneticField` into `out` (cleared first).
pub fn encode_magnetic_field(m: &MagneticField, out: &mut Vec<u8>) {
    let mut w = CdrWriter::new(out);
    write_header(&mut w, m.stamp, &m.frame_id);
    w.f64s(&m.magnetic_field);
    w.f64s(&[0.0; 9]);
}

/// Decode an `Imu` (covariances are skipped).
pub fn decode_imu(buf: &[u8]) -> Result<Imu, CdrError> {
    let mut r = CdrReader::new(buf)?;
    let (stamp, frame_id) = read_header(&mut r)?;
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
    let mut r = CdrReader::new(buf)?;
    let (stamp, frame_id) = read_header(&mut r)?;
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
