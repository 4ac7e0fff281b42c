//! Lines out of a byte stream that arrives in arbitrary chunks (a serial port).
//!
//! [`LineFramer`] is the streaming twin of the file reader's line splitting
//! (`docs/input-formats.md`): lines end at `\n`, one `\r` before it is dropped,
//! a line that is not complete yet is carried over to the next chunk, and a
//! line longer than the limit is cut: its bytes are discarded as they come
//! (memory stays bounded) and it is reported once, as [`Frame::Overlong`],
//! when its terminator arrives. Bytes are never interpreted here, so noise and
//! non-UTF-8 stay inside their own line and are rejected by the parser, never
//! merged with a neighbour.

/// One line out of the framer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame<'a> {
    /// A complete line, without its `\n` and without one `\r` before it.
    Line(&'a [u8]),
    /// A line longer than the limit; its bytes were discarded.
    Overlong {
        /// Its full length without the terminator.
        len: usize,
    },
}

/// Splits a byte stream into lines; see the [module documentation](self).
#[derive(Debug, Clone)]
pub struct LineFramer {
    buf: Vec<u8>,
    max: usize,
    /// Length of the current line so far (also past the limit).
    len: usize,
    /// The current line is past the limit and its bytes are being discarded.
    overflow: bool,
    /// Last byte of the current line (to drop a `\r` of a cut line from its length).
    last: Option<u8>,
}

impl LineFramer {
    /// A framer for lines of at most `max_line_bytes` bytes (without terminator).
    pub fn new(max_line_bytes: usize) -> LineFramer {
        LineFramer {
            buf: Vec::with_capacity(max_line_bytes + 1),
            max: max_line_bytes,
            len: 0,
            overflow: false,
            last: None,
        }
    }

    /// The line limit.
    pub fn max_line_bytes(&self) -> usize {
        self.max
    }

    /// Bytes of an incomplete line waiting for its terminator.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Feed a chunk; `on_frame` is called for every line it completes, in order.
    pub fn push(&mut self, mut chunk: &[u8], mut on_frame: impl FnMut(Frame<'_>)) {
        while !chunk.is_empty() {
            match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    self.extend(&chunk[..i]);
                    self.emit(&mut on_frame);
                    chunk = &chunk[i + 1..];
                }
                None => {
                    self.extend(chunk);
                    chunk = &[];
                }
            }
        }
    }

    /// Discard the incomplete line (the device went away in the middle of it);
    /// returns its length so far, `None` when there was none.
    pub fn take_partial(&mut self) -> Option<usize> {
        let len = self.len;
        self.reset();
        (len > 0).then_some(len)
    }

    fn reset(&mut self) {
        self.buf.clear();
        self.len = 0;
        self.overflow = false;
        self.last = None;
    }

    fn extend(&mut self, bytes: &[u8]) {
        let Some(&last) = bytes.last() else { return };
        self.len += bytes.len();
        self.last = Some(last);
        if !self.overflow {
            // room for the limit plus one `\r`
            if self.buf.len() + bytes.len() <= self.max + 1 {
                self.buf.extend_from_slice(bytes);
            } else {
                self.overflow = true;
                self.buf.clear();
            }
        }
    }

    fn emit(&mut self, on_frame: &mut impl FnMut(Frame<'_>)) {
        let cr = usize::from(self.last == Some(b'\r'));
        let len = self.len - cr;
        if self.overflow || len > self.max {
            on_frame(Frame::Overlong { len });
        } else {
            on_frame(Frame::Line(&self.buf[..len]));
        }
        self.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[derive(Debug, Clone, PartialEq, Eq)]
    enum Owned {
        Line(Vec<u8>),
        Overlong(usize),
    }

    fn frames(f: &mut LineFramer, chunk: &[u8], out: &mut Vec<Owned>) {
        f.push(chunk, |fr| {
            out.push(match fr {
                Frame::Line(l) => Owned::Line(l.to_vec()),
                Frame::Overlong { len } => Owned::Overlong(len),
            })
        });
    }

    /// The reference: split the whole stream at once.
    fn reference(stream: &[u8], max: usize) -> (Vec<Owned>, usize) {
        let mut parts: Vec<&[u8]> = stream.split(|&b| b == b'\n').collect();
        let tail = parts.pop().map_or(0, <[u8]>::len);
        let lines = parts
            .into_iter()
            .map(|l| {
                let l = l.strip_suffix(b"\r").unwrap_or(l);
                if l.len() > max { Owned::Overlong(l.len()) } else { Owned::Line(l.to_vec()) }
            })
            .collect();
        (lines, tail)
    }

    #[test]
    fn lines_terminators_and_carry_over() {
        let mut f = LineFramer::new(10);
        let mut out = Vec::new();
        frames(&mut f, b"ab\r\ncd", &mut out);
        assert_eq!(out, [Owned::Line(b"ab".to_vec())]);
        assert_eq!(f.pending(), 2);
        frames(&mut f, b"e\n\n\r\nx\ry\n", &mut out);
        assert_eq!(
            out,
            [
                Owned::Line(b"ab".to_vec()),
                Owned::Line(b"cde".to_vec()),
                Owned::Line(b"".to_vec()),
                Owned::Line(b"".to_vec()),
                Owned::Line(b"x\ry".to_vec()),
            ]
        );
    }

    #[test]
    fn overlong_lines_are_cut_once_and_memory_stays_bounded() {
        let mut f = LineFramer::new(8);
        let mut out = Vec::new();
        // exactly the limit, with and without CR
        frames(&mut f, b"12345678\r\n12345678\n", &mut out);
        assert_eq!(out.len(), 2);
        assert!(out.iter().all(|o| *o == Owned::Line(b"12345678".to_vec())));
        out.clear();
        for _ in 0..1000 {
            frames(&mut f, b"0123456789", &mut out);
        }
        assert!(out.is_empty());
        assert!(f.buf.capacity() <= 64, "the framer keeps at most the limit");
        frames(&mut f, b"\r\nok\n", &mut out);
        assert_eq!(out, [Owned::Overlong(10_000), Owned::Line(b"ok".to_vec())]);
        // one byte over
        out.clear();
        frames(&mut f, b"123456789\n", &mut out);
        assert_eq!(out, [Owned::Overlong(9)]);
    }

    #[test]
    fn partial_line_is_taken_on_loss() {
        let mut f = LineFramer::new(8);
        let mut out = Vec::new();
        frames(&mut f, b"1 2 3", &mut out);
        assert_eq!(f.take_partial(), Some(5));
        assert_eq!(f.take_partial(), None);
        frames(&mut f, b"4\n", &mut out);
        assert_eq!(out, [Owned::Line(b"4".to_vec())], "the partial never merges with the next line");
    }

    proptest! {
        #[test]
        fn arbitrary_chunking_yields_the_same_lines(
            stream in proptest::collection::vec(
                prop_oneof![
                    4 => Just(b'\n'), 3 => Just(b'\r'), 2 => Just(b' '),
                    10 => b'0'..=b'9', 2 => any::<u8>()
                ],
                0..600),
            cuts in proptest::collection::vec(0usize..600, 0..40),
            max in 1usize..40,
        ) {
            let (want, tail) = reference(&stream, max);
            let mut cuts: Vec<usize> = cuts.into_iter().map(|c| c.min(stream.len())).collect();
            cuts.sort_unstable();
            let mut f = LineFramer::new(max);
            let mut got = Vec::new();
            let mut at = 0;
            for c in cuts.into_iter().chain([stream.len()]) {
                frames(&mut f, &stream[at..c], &mut got);
                at = c;
            }
            prop_assert_eq!(&got, &want);
            prop_assert_eq!(f.pending(), tail);
            // and byte by byte
            let mut f = LineFramer::new(max);
            let mut got = Vec::new();
            for b in &stream {
                frames(&mut f, std::slice::from_ref(b), &mut got);
            }
            prop_assert_eq!(got, want);
        }
    }
}
