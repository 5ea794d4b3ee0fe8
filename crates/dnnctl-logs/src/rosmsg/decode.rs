//! Running a compiled [`Plan`] on one message's bytes: a cursor over CDR (aligned, either
//! byte order) or ROS 1 (packed, little-endian) data, and the reasons a message fails to
//! decode.

use super::*;

pub(super) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    origin: usize,
    big_endian: bool,
    align: bool,
}

/// Why a message did not decode; formatted only when reported.
#[derive(Debug, Clone, Copy)]
pub(super) enum Fail {
    Short { at: usize, need: usize, len: usize },
    EmptyString { at: usize },
    TooMany { n: usize, len: usize },
}

impl Fail {
    fn describe(self) -> String {
        match self {
            Fail::Short { at, need, len } => format!(
                "message ends at byte {len} but {need} more bytes were expected at byte {at}"
            ),
            Fail::EmptyString { at } => {
                format!("CDR string at byte {at} has length 0 (expected at least its NUL)")
            }
            Fail::TooMany { n, len } => {
                format!("array of {n} elements cannot fit in a {len}-byte message")
            }
        }
    }
}

impl Cursor<'_> {
    #[inline(always)]
    fn need(&self, n: usize) -> Result<(), Fail> {
        if self.pos.checked_add(n).is_some_and(|e| e <= self.buf.len()) {
            Ok(())
        } else {
            Err(Fail::Short {
                at: self.pos,
                need: n,
                len: self.buf.len(),
            })
        }
    }

    #[inline(always)]
    fn align_to(&mut self, a: usize) {
        if self.align && a > 1 {
            let rel = self.pos - self.origin;
            self.pos += (a - rel % a) % a;
        }
    }

    #[inline(always)]
    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], Fail> {
        self.need(N)?;
        let mut b = [0u8; N];
        b.copy_from_slice(&self.buf[self.pos..self.pos + N]);
        if self.big_endian {
            b.reverse();
        }
        self.pos += N;
        Ok(b)
    }

    #[inline(always)]
    fn u32(&mut self) -> Result<u32, Fail> {
        self.align_to(4);
        Ok(u32::from_le_bytes(self.bytes::<4>()?))
    }
}

/// What [`Plan::run_each`] calls per row: the numbers and the strings (bytes of the message).
pub type EmitRow<'a> = dyn FnMut(&[f64], &[&[u8]]) + 'a;

/// A row inside the decoder: the strings as byte ranges of the message.
type EmitSpans<'a> = dyn FnMut(&[f64], &[(usize, usize)]) + 'a;

impl Plan {
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Decodes one message, writing the requested values into `out` (length `slots()`).
    /// For a plan with strings or `each`, use [`Plan::run_each`].
    pub fn run(&self, data: &[u8], out: &mut [f64]) -> Result<(), String> {
        let mut spans = [(0usize, 0usize); MAX_STRINGS];
        self.decode(data, out, &mut spans, &mut |_, _| {})
    }

    /// Decodes one message and calls `emit` with the values and the strings of each row:
    /// once, or once per element of the `each` array.
    pub fn run_each(
        &self,
        data: &[u8],
        out: &mut [f64],
        emit: &mut EmitRow<'_>,
    ) -> Result<(), String> {
        let mut spans = [(0usize, 0usize); MAX_STRINGS];
        let n = self.strings;
        let mut row = |out: &[f64], spans: &[(usize, usize)]| {
            let mut s: [&[u8]; MAX_STRINGS] = [&[]; MAX_STRINGS];
            for (k, &(a, b)) in spans.iter().enumerate().take(n) {
                s[k] = &data[a..b];
            }
            emit(out, &s[..n]);
        };
        self.decode(data, out, &mut spans, &mut row)?;
        if !self.each {
            row(out, &spans);
        }
        Ok(())
    }

    fn decode(
        &self,
        data: &[u8],
        out: &mut [f64],
        spans: &mut [(usize, usize); MAX_STRINGS],
        emit: &mut EmitSpans<'_>,
    ) -> Result<(), String> {
        out.iter_mut().for_each(|v| *v = 0.0);
        let mut c = match self.wire {
            Wire::Cdr => {
                if data.len() < 4 {
                    return Err(format!(
                        "CDR message of {} bytes has no 4-byte encapsulation header",
                        data.len()
                    ));
                }
                let big_endian = match data[1] {
                    0x00 => true,
                    0x01 => false,
                    k => {
                        return Err(format!(
                            "unsupported CDR encapsulation kind 0x{k:02X} (expected plain CDR, 0x00 or 0x01)"
                        ))
                    }
                };
                Cursor {
                    buf: data,
                    pos: 4,
                    origin: 4,
                    big_endian,
                    align: true,
                }
            }
            Wire::Ros1 => Cursor {
                buf: data,
                pos: 0,
                origin: 0,
                big_endian: false,
                align: false,
            },
        };
        let mut ctx = Ctx { out, spans, emit };
        run_ops(&self.ops, &mut c, &mut ctx, self.wire).map_err(Fail::describe)
    }
}

/// Where a running plan puts what it reads.
pub(super) struct Ctx<'o, 'e> {
    out: &'o mut [f64],
    spans: &'o mut [(usize, usize); MAX_STRINGS],
    emit: &'e mut EmitSpans<'e>,
}

fn repeat_count(n: &Option<usize>, c: &mut Cursor) -> Result<usize, Fail> {
    let n = match n {
        Some(n) => *n,
        None => c.u32()? as usize,
    };
    if n > c.buf.len() {
        return Err(Fail::TooMany {
            n,
            len: c.buf.len(),
        });
    }
    Ok(n)
}

pub(super) fn run_ops(ops: &[Op], c: &mut Cursor, ctx: &mut Ctx, wire: Wire) -> Result<(), Fail> {
    for op in ops {
        match op {
            Op::Str(store) => {
                c.align_to(4);
                let n = u32::from_le_bytes(c.bytes()?) as usize;
                if wire == Wire::Cdr && n == 0 {
                    return Err(Fail::EmptyString { at: c.pos - 4 });
                }
                c.need(n)?;
                let (a, mut b) = (c.pos, c.pos + n);
                if wire == Wire::Cdr && c.buf[b - 1] == 0 {
                    b -= 1;
                }
                c.pos += n;
                if let Some(slot) = store {
                    ctx.spans[*slot] = (a, b);
                }
            }
            Op::Each(n, sub) => {
                let n = repeat_count(n, c)?;
                for _ in 0..n {
                    ctx.out.iter_mut().for_each(|v| *v = 0.0);
                    *ctx.spans = [(0, 0); MAX_STRINGS];
                    run_ops(sub, c, ctx, wire)?;
                    (ctx.emit)(ctx.out, &ctx.spans[..]);
                }
            }
            Op::Prim(p, store) => {
                let v = read_prim(*p, c, wire)?;
                if let Some((slot, scale)) = store {
                    ctx.out[*slot] += match scale {
                        Scale::One | Scale::Str => v,
                        Scale::Nano => v * 1e-9,
                    };
                }
            }
            Op::SkipPrims(p, n) => {
                let n = match n {
                    Some(n) => *n,
                    None => c.u32()? as usize,
                };
                if *p == Prim::Str {
                    for _ in 0..n {
                        read_prim(Prim::Str, c, wire)?;
                    }
                } else if n > 0 {
                    c.align_to(p.align());
                    let len = n.checked_mul(p.size()).ok_or(Fail::TooMany {
                        n,
                        len: c.buf.len(),
                    })?;
                    c.need(len)?;
                    c.pos += len;
                }
            }
            Op::Repeat(n, sub) => {
                let n = repeat_count(n, c)?;
                for _ in 0..n {
                    run_ops(sub, c, ctx, wire)?;
                }
            }
        }
    }
    Ok(())
}

#[inline(always)]
pub(super) fn read_prim(p: Prim, c: &mut Cursor, wire: Wire) -> Result<f64, Fail> {
    c.align_to(p.align());
    Ok(match p {
        Prim::Bool | Prim::U8 => c.bytes::<1>()?[0] as f64,
        Prim::I8 => c.bytes::<1>()?[0] as i8 as f64,
        Prim::I16 => i16::from_le_bytes(c.bytes()?) as f64,
        Prim::U16 => u16::from_le_bytes(c.bytes()?) as f64,
        Prim::I32 => i32::from_le_bytes(c.bytes()?) as f64,
        Prim::U32 => u32::from_le_bytes(c.bytes()?) as f64,
        Prim::I64 => i64::from_le_bytes(c.bytes()?) as f64,
        Prim::U64 => u64::from_le_bytes(c.bytes()?) as f64,
        Prim::F32 => f32::from_le_bytes(c.bytes()?) as f64,
        Prim::F64 => f64::from_le_bytes(c.bytes()?),
        Prim::Time => {
            let s = u32::from_le_bytes(c.bytes()?) as f64;
            let ns = u32::from_le_bytes(c.bytes()?) as f64;
            s + ns * 1e-9
        }
        Prim::Duration => {
            let s = i32::from_le_bytes(c.bytes()?) as f64;
            let ns = i32::from_le_bytes(c.bytes()?) as f64;
            s + ns * 1e-9
        }
        Prim::Str => {
            let n = u32::from_le_bytes(c.bytes()?) as usize;
            if wire == Wire::Cdr && n == 0 {
                return Err(Fail::EmptyString { at: c.pos - 4 });
            }
            c.need(n)?;
            c.pos += n;
            0.0
        }
    })
}
