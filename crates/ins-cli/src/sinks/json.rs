//! A small JSON object writer for the MCAP logger's messages: straight into a
//! reused buffer, numbers through `ryu` / `itoa`, no intermediate values.
//!
//! It writes what `serde_json` would for the same fields (same key order, no
//! spaces; non-finite numbers as `null`), only without the per-message
//! serializer machinery: the logger writes several messages per sample, and
//! at hundreds of thousands of samples per second that machinery was a good
//! part of its cost (docs/mcap.md, "Cost").
//!
//! Numbers come in two precisions:
//! - [`Obj::f64`]: the shortest text that parses back to the same `f64`
//!   (inputs, times: a replay of the file must reproduce the run exactly);
//! - [`Obj::f32`]: the value rounded to `f32` and written as the shortest text
//!   that parses back to that `f32` (at most 9 significant digits, relative
//!   error below 6e-8): the outputs, whose full-precision copies are the CDR
//!   channels and the trajectory CSV.

/// A number already formatted, to be written into several messages (the
/// position and attitude appear in three of them) at the cost of a copy.
#[derive(Clone, Copy)]
pub struct Num {
    len: u8,
    text: [u8; 24],
}

impl Num {
    fn from_str(s: &str) -> Num {
        let mut text = [0u8; 24];
        // ryu writes at most 24 bytes for an f64, 16 for an f32; "null" is 4
        let n = s.len().min(24);
        text[..n].copy_from_slice(&s.as_bytes()[..n]);
        Num { len: n as u8, text }
    }

    /// Full `f64` precision (`null` if not finite).
    pub fn f64(v: f64) -> Num {
        if v.is_finite() { Num::from_str(ryu::Buffer::new().format_finite(v)) } else { Num::from_str("null") }
    }

    /// `f32` precision (`null` if not finite; beyond the `f32` range the `f64` is kept).
    pub fn f32(v: f64) -> Num {
        let x = v as f32;
        if x.is_finite() { Num::from_str(ryu::Buffer::new().format_finite(x)) } else { Num::f64(v) }
    }

    /// The text.
    pub fn as_bytes(&self) -> &[u8] {
        &self.text[..usize::from(self.len)]
    }
}

/// One JSON object being written into a buffer.
pub struct Obj<'a> {
    out: &'a mut Vec<u8>,
    first: bool,
}

impl<'a> Obj<'a> {
    /// Clear `out` and open an object.
    pub fn start(out: &'a mut Vec<u8>) -> Self {
        out.clear();
        out.push(b'{');
        Obj { out, first: true }
    }

    /// Open an object nested at the end of `out` (no clearing).
    fn nested(out: &'a mut Vec<u8>) -> Self {
        out.push(b'{');
        Obj { out, first: true }
    }

    /// Keys are the logger's own identifiers: written without escaping.
    fn key(&mut self, k: &str) {
        debug_assert!(k.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'), "{k}");
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
        self.out.push(b'"');
        self.out.extend_from_slice(k.as_bytes());
        self.out.extend_from_slice(b"\":");
    }

    /// An unsigned integer field.
    pub fn u64(&mut self, k: &str, v: u64) -> &mut Self {
        self.key(k);
        self.out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
        self
    }

    /// A signed integer field.
    pub fn i64(&mut self, k: &str, v: i64) -> &mut Self {
        self.key(k);
        self.out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
        self
    }

    /// A boolean field.
    pub fn bool(&mut self, k: &str, v: bool) -> &mut Self {
        self.key(k);
        self.out.extend_from_slice(if v { b"true" } else { b"false" });
        self
    }

    /// A string field.
    pub fn str(&mut self, k: &str, v: &str) -> &mut Self {
        self.key(k);
        string(self.out, v);
        self
    }

    /// A number, full `f64` precision.
    pub fn f64(&mut self, k: &str, v: f64) -> &mut Self {
        self.key(k);
        f64_text(self.out, v);
        self
    }

    /// A number, `f32` precision.
    pub fn f32(&mut self, k: &str, v: f64) -> &mut Self {
        self.key(k);
        f32_text(self.out, v);
        self
    }

    /// A number or `null`, full precision.
    pub fn opt_f64(&mut self, k: &str, v: Option<f64>) -> &mut Self {
        match v {
            Some(x) => self.f64(k, x),
            None => self.null(k),
        }
    }

    /// A number or `null`, `f32` precision.
    pub fn opt_f32(&mut self, k: &str, v: Option<f64>) -> &mut Self {
        match v {
            Some(x) => self.f32(k, x),
            None => self.null(k),
        }
    }

    /// A boolean or `null`.
    pub fn opt_bool(&mut self, k: &str, v: Option<bool>) -> &mut Self {
        match v {
            Some(b) => self.bool(k, b),
            None => self.null(k),
        }
    }

    /// `null`.
    pub fn null(&mut self, k: &str) -> &mut Self {
        self.key(k);
        self.out.extend_from_slice(b"null");
        self
    }

    /// An array of numbers, full precision.
    pub fn f64s(&mut self, k: &str, v: &[f64]) -> &mut Self {
        self.key(k);
        array(self.out, v, f64_text);
        self
    }

    /// An array of numbers, `f32` precision.
    pub fn f32s(&mut self, k: &str, v: &[f64]) -> &mut Self {
        self.key(k);
        array(self.out, v, f32_text);
        self
    }

    /// An array of numbers (full precision) or `null`.
    pub fn opt_f64s(&mut self, k: &str, v: Option<&[f64]>) -> &mut Self {
        match v {
            Some(v) => self.f64s(k, v),
            None => self.null(k),
        }
    }

    /// A pre-formatted number.
    pub fn num(&mut self, k: &str, v: &Num) -> &mut Self {
        self.key(k);
        self.out.extend_from_slice(v.as_bytes());
        self
    }

    /// An array of pre-formatted numbers.
    pub fn nums(&mut self, k: &str, v: &[Num]) -> &mut Self {
        self.key(k);
        self.out.push(b'[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(b',');
            }
            self.out.extend_from_slice(x.as_bytes());
        }
        self.out.push(b']');
        self
    }

    /// An array of integers.
    pub fn i16s(&mut self, k: &str, v: &[i16]) -> &mut Self {
        self.key(k);
        self.out.push(b'[');
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                self.out.push(b',');
            }
            self.out.extend_from_slice(itoa::Buffer::new().format(*x).as_bytes());
        }
        self.out.push(b']');
        self
    }

    /// A nested object, filled by `f`.
    pub fn obj(&mut self, k: &str, f: impl FnOnce(&mut Obj<'_>)) -> &mut Self {
        self.key(k);
        let mut inner = Obj::nested(self.out);
        f(&mut inner);
        inner.end();
        self
    }

    /// Close the object.
    pub fn end(&mut self) {
        self.out.push(b'}');
    }
}

fn array(out: &mut Vec<u8>, v: &[f64], num: fn(&mut Vec<u8>, f64)) {
    out.push(b'[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        num(out, *x);
    }
    out.push(b']');
}

fn f64_text(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        out.extend_from_slice(ryu::Buffer::new().format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

fn f32_text(out: &mut Vec<u8>, v: f64) {
    let x = v as f32;
    if x.is_finite() {
        out.extend_from_slice(ryu::Buffer::new().format_finite(x).as_bytes());
    } else {
        // non-finite, or finite but beyond the f32 range: keep the f64
        f64_text(out, v);
    }
}

/// A JSON string with the escapes JSON requires.
fn string(out: &mut Vec<u8>, s: &str) {
    out.push(b'"');
    if !s.bytes().any(|b| b < 0x20 || b == b'"' || b == b'\\') {
        out.extend_from_slice(s.as_bytes());
        out.push(b'"');
        return;
    }
    for &b in s.as_bytes() {
        match b {
            b'"' => out.extend_from_slice(b"\\\""),
            b'\\' => out.extend_from_slice(b"\\\\"),
            0..=0x1f => {
                const HEX: &[u8; 16] = b"0123456789abcdef";
                out.extend_from_slice(&[
                    b'\\',
                    b'u',
                    b'0',
                    b'0',
                    HEX[usize::from(b >> 4)],
                    HEX[usize::from(b & 15)],
                ]);
            }
            _ => out.push(b),
        }
    }
    out.push(b'"');
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(f: impl FnOnce(&mut Obj<'_>)) -> String {
        let mut buf = b"stale".to_vec();
        let mut o = Obj::start(&mut buf);
        f(&mut o);
        o.end();
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn writes_valid_json_that_serde_reads_back() {
        let s = text(|o| {
            o.u64("index", 42)
                .i64("neg", -7)
                .f64("t", 0.1)
                .f32("x", 1.0 / 3.0)
                .opt_f64("none", None)
                .opt_f32("some", Some(2.5))
                .bool("b", true)
                .opt_bool("nb", None)
                .str("s", "a\"b\\c\n")
                .f64s("v", &[1.0, -2.25, f64::NAN])
                .f32s("w", &[1e-9, 3e38, 1e300])
                .i16s("i", &[-32768, 0, 32767])
                .obj("o", |o| {
                    o.u64("sec", 1).u64("nsec", 2);
                });
        });
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["index"], 42);
        assert_eq!(v["neg"], -7);
        assert_eq!(v["t"].as_f64(), Some(0.1));
        assert_eq!(v["x"].as_f64().map(|x| x as f32), Some((1.0f64 / 3.0) as f32));
        assert!(v["x"].to_string().len() <= 11, "f32 precision: {}", v["x"]);
        assert!(v["none"].is_null() && v["nb"].is_null());
        assert_eq!(v["some"].as_f64(), Some(2.5));
        assert_eq!(v["b"], true);
        assert_eq!(v["s"], "a\"b\\c\n");
        assert_eq!(v["v"], serde_json::json!([1.0, -2.25, null]));
        assert_eq!(v["w"][1].as_f64().map(|x| x as f32), Some(3e38f32));
        assert_eq!(v["w"][2].as_f64(), Some(1e300), "beyond the f32 range the f64 is kept");
        assert_eq!(v["i"], serde_json::json!([-32768, 0, 32767]));
        assert_eq!(v["o"], serde_json::json!({"sec": 1, "nsec": 2}));
        // pre-formatted numbers are the same text
        let s2 = text(|o| {
            o.num("x", &Num::f32(1.0 / 3.0)).nums("v", &[Num::f64(1.0), Num::f64(-2.25), Num::f64(f64::NAN)]);
            o.num("big", &Num::f32(-1e300)).num("min", &Num::f64(f64::MIN_POSITIVE * 0.5));
        });
        let v2: serde_json::Value = serde_json::from_str(&s2).unwrap();
        assert_eq!(v2["x"], v["x"]);
        assert_eq!(v2["v"], v["v"]);
        assert_eq!(v2["big"].as_f64(), Some(-1e300));
        assert_eq!(v2["min"].as_f64(), Some(f64::MIN_POSITIVE * 0.5), "{s2}");
    }

    #[test]
    fn full_precision_numbers_parse_back_exactly() {
        let mut x = 0.123_456_789_012_345_67_f64;
        for _ in 0..1000 {
            x = (x * 7919.0 + 0.271_828).fract() * 1e3 - 500.0;
            let s = text(|o| {
                o.f64("x", x);
            });
            let t = &s[5..s.len() - 1];
            assert_eq!(t.parse::<f64>().unwrap(), x, "{s}");
        }
    }
}
