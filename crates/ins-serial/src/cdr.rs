//! Little-endian plain CDR (XCDR1, as rosbag2 writes it): the encoding of the
//! MCAP channels that Foxglove and rerun decode from a `ros2msg` schema —
//! `/ins/input` here ([`crate::mcap::InputMessage`]) and the ROS 2 messages of
//! the logger (`sensor_msgs/msg/Imu`, `MagneticField` in `ins-cli`).
//!
//! A 4-byte encapsulation header (`00 01 00 00`), then every field in order,
//! each primitive aligned to its own size counted from the end of the header;
//! strings are a `u32` length (including the terminating NUL), the bytes and a
//! NUL; fixed arrays (`float64[3]`) have no length.

/// The encapsulation header of little-endian plain CDR.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writer into a reused buffer (cleared, then the header).
#[derive(Debug)]
pub struct CdrWriter<'a> {
    out: &'a mut Vec<u8>,
}

impl<'a> CdrWriter<'a> {
    /// Start a message in `out` (cleared first).
    pub fn new(out: &'a mut Vec<u8>) -> Self {
        out.clear();
        out.extend_from_slice(&HEADER);
        CdrWriter { out }
    }
    fn align(&mut self, n: usize) {
        while !(self.out.len() - HEADER.len()).is_multiple_of(n) {
            self.out.push(0);
        }
    }
    /// A `uint8` / `int8` / `bool` byte.
    pub fn u8(&mut self, v: u8) {
        self.out.push(v);
    }
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// A `uint64`.
    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// A fixed `float64[N]` array (or consecutive `float64` fields).
    pub fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.f64(*x);
        }
    }
    /// A `string`.
    pub fn string(&mut self, s: &str) {
        // lengths beyond u32 cannot occur for the frame ids written here
        self.u32(u32::try_from(s.len() + 1).unwrap_or(u32::MAX));
        self.out.extend_from_slice(s.as_bytes());
        self.out.push(0);
    }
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

/// Reader of a message written as [`CdrWriter`] writes it.
#[derive(Debug)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Check the header of `buf` and read from after it.
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        let head: [u8; 4] = buf.get(..4).and_then(|h| h.try_into().ok()).ok_or(CdrError::Short(buf.len()))?;
        if head != HEADER {
            return Err(CdrError::Encapsulation(head));
        }
        Ok(CdrReader { buf, pos: 4 })
    }
    /// The next `N` bytes, aligned to `N`.
    pub fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        while !(self.pos - HEADER.len()).is_multiple_of(N) {
            self.pos += 1;
        }
        let b = self.buf.get(self.pos..self.pos + N).ok_or(CdrError::Short(self.buf.len()))?;
        self.pos += N;
        b.try_into().map_err(|_| CdrError::Short(self.buf.len()))
    }
    /// A `uint8` / `int8` / `bool` byte.
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take::<1>()?[0])
    }
    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }
    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.take::<4>()?))
    }
    /// A `uint64`.
    pub fn u64(&mut self) -> Result<u64, CdrError> {
        Ok(u64::from_le_bytes(self.take::<8>()?))
    }
    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take::<8>()?))
    }
    /// A fixed `float64[N]` array.
    pub fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f64()?;
        }
        Ok(v)
    }
    /// A `string`.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let len = self.u32()? as usize;
        let bytes = self.buf.get(self.pos..self.pos + len).ok_or(CdrError::Short(self.buf.len()))?;
        self.pos += len;
        let text = bytes.strip_suffix(&[0]).ok_or(CdrError::BadString)?;
        Ok(std::str::from_utf8(text).map_err(|_| CdrError::BadString)?.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_align_from_the_end_of_the_header() {
        let mut buf = Vec::new();
        let mut w = CdrWriter::new(&mut buf);
        w.u8(7);
        w.f64(1.5);
        w.string("ab");
        w.u64(9);
        assert_eq!(&buf[..5], &[0, 1, 0, 0, 7]);
        // u8, 7 padding, f64, length, "ab\0", 1 padding, u64
        assert_eq!(buf.len(), 4 + (1 + 7) + 8 + 4 + 3 + 1 + 8);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u8().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.string().unwrap(), "ab");
        assert_eq!(r.u64().unwrap(), 9);
        assert_eq!(r.u8(), Err(CdrError::Short(buf.len())));
        assert_eq!(CdrReader::new(&[1, 0, 0, 0]).unwrap_err(), CdrError::Encapsulation([1, 0, 0, 0]));
    }
}
