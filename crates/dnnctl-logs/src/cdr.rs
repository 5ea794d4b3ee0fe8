//! A little-endian CDR (XCDR1, as ROS 2 uses) encoder for the few fixed message shapes the
//! writer emits. Written by hand rather than through serde: the shapes are four, and the
//! encoder is then a straight sequence of aligned stores.
//!
//! Alignment is relative to the first byte after the 4-byte encapsulation header.

pub struct CdrWriter {
    buf: Vec<u8>,
    /// Where this payload starts in `buf` (its encapsulation header).
    start: usize,
}

impl CdrWriter {
    /// Starts a payload with the CDR little-endian encapsulation header `00 01 00 00` (the
    /// tests' encoder; the writer appends to its batch with [`CdrWriter::append_to`]).
    #[cfg(test)]
    pub fn new() -> Self {
        Self::append_to(Vec::with_capacity(128))
    }

    /// Starts a payload at the end of `buf` (what is already in it is kept): the MCAP writer
    /// encodes a batch of messages back to back into one buffer, allocating nothing per
    /// message once the buffer has grown.
    pub fn append_to(mut buf: Vec<u8>) -> Self {
        let start = buf.len();
        buf.extend_from_slice(&[0, 1, 0, 0]);
        CdrWriter { buf, start }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - self.start - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// The values back to back: aligned once, as each after the first is aligned already.
    pub fn f64s(&mut self, v: &[f64]) {
        self.align(8);
        let start = self.buf.len();
        self.buf.resize(start + 8 * v.len(), 0);
        for (bytes, x) in self.buf[start..].chunks_exact_mut(8).zip(v) {
            bytes.copy_from_slice(&x.to_le_bytes());
        }
    }

    /// `n` zeros as f64 (`0.0` is eight zero bytes), as [`CdrWriter::f64s`] would write them.
    pub fn zero_f64s(&mut self, n: usize) {
        self.align(8);
        self.buf.resize(self.buf.len() + 8 * n, 0);
    }

    /// A CDR string: u32 length including the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `builtin_interfaces/Time` from nanoseconds.
    pub fn time_ns(&mut self, ns: u64) {
        self.i32((ns / 1_000_000_000) as i32);
        self.u32((ns % 1_000_000_000) as u32);
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast paths write what one aligned value after another would.
    #[test]
    fn arrays_and_zeros_are_the_values_one_by_one() {
        let values = [1.5, -0.0, f64::MAX, 3e-300];
        let (mut a, mut b, mut c) = (CdrWriter::new(), CdrWriter::new(), CdrWriter::new());
        for w in [&mut a, &mut b, &mut c] {
            w.u32(7); // misaligned for a f64 by 4 bytes
        }
        a.f64s(&values);
        a.zero_f64s(3);
        b.align(8);
        for x in values.iter().chain(&[0.0; 3]) {
            b.buf.extend_from_slice(&x.to_le_bytes());
        }
        c.f64s(&values);
        c.f64s(&[0.0; 3]);
        let want = b.into_bytes();
        assert_eq!(want.len(), 4 + 4 + 4 + 8 * 7);
        assert_eq!(a.into_bytes(), want);
        assert_eq!(c.into_bytes(), want);
    }
}
