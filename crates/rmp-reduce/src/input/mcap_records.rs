//! Length checks for MCAP record bodies, before anything parses them.
//!
//! The `mcap` crate's record parser (binrw) sizes a string, byte array or map
//! from its length prefix before reading it, so a Schema whose name claims
//! 4 GiB inside a 100-byte record makes it allocate 4 GiB (and abort). Every
//! record body the reader hands to that parser (the summary section) or parses
//! itself (Schema, Channel, Message in the data section) is first checked
//! here: each length prefix must fit in what is left of the record.

/// One field of a record body.
#[derive(Debug, Clone, Copy)]
enum F {
    U8,
    U16,
    U32,
    U64,
    /// `u32` length + UTF-8 bytes.
    Str,
    /// `u32` length + bytes.
    Bytes32,
    /// `u64` length + bytes.
    Bytes64,
    /// `u32` byte length + (string, string) pairs.
    MapStrStr,
    /// `u32` byte length + (u16, u64) pairs.
    MapU16U64,
    /// `u32` byte length + (u64, u64) pairs.
    ArrU64U64,
    /// Whatever is left.
    Rest,
}

use F::*;

/// The layout of each record type of the MCAP spec (v0).
fn layout(opcode: u8) -> Option<&'static [F]> {
    Some(match opcode {
        0x01 => &[Str, Str],                                          // Header
        0x02 => &[U64, U64, U32],                                     // Footer
        0x03 => &[U16, Str, Str, Bytes32],                            // Schema
        0x04 => &[U16, U16, Str, Str, MapStrStr],                     // Channel
        0x05 => &[U16, U32, U64, U64, Rest],                          // Message
        0x06 => &[U64, U64, U64, U32, Str, Bytes64],                  // Chunk
        0x07 => &[U16, ArrU64U64],                                    // Message Index
        0x08 => &[U64, U64, U64, U64, MapU16U64, U64, Str, U64, U64], // Chunk Index
        0x09 => &[U64, U64, Str, Str, Bytes64, U32],                  // Attachment
        0x0A => &[U64, U64, U64, U64, U64, Str, Str],                 // Attachment Index
        0x0B => &[U64, U16, U32, U32, U32, U32, U64, U64, MapU16U64], // Statistics
        0x0C => &[Str, MapStrStr],                                    // Metadata
        0x0D => &[U64, U64, Str],                                     // Metadata Index
        0x0E => &[U8, U64, U64],                                      // Summary Offset
        0x0F => &[U32],                                               // Data End
        _ => return None,
    })
}

/// A bounds-checked little-endian cursor.
#[derive(Debug, Clone, Copy)]
pub struct Cursor<'a> {
    buf: &'a [u8],
}

impl<'a> Cursor<'a> {
    /// Over `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf }
    }

    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.buf.len()
    }

    /// The next `n` bytes, or `None` if fewer are left.
    pub fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if n > self.buf.len() {
            return None;
        }
        let (head, tail) = self.buf.split_at(n);
        self.buf = tail;
        Some(head)
    }

    /// A `u16`.
    pub fn u16(&mut self) -> Option<u16> {
        self.take(2).map(|b| u16::from_le_bytes([b[0], b[1]]))
    }

    /// A `u32`.
    pub fn u32(&mut self) -> Option<u32> {
        let b = self.take(4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A `u64`.
    pub fn u64(&mut self) -> Option<u64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Some(u64::from_le_bytes(a))
    }

    /// A `u32`-prefixed byte string.
    pub fn bytes32(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.u32()?).ok()?;
        self.take(n)
    }

    /// A `u32`-prefixed UTF-8 string.
    pub fn string(&mut self) -> Option<&'a str> {
        std::str::from_utf8(self.bytes32()?).ok()
    }

    /// The rest.
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.buf)
    }
}

fn field(c: &mut Cursor<'_>, f: F) -> Option<()> {
    match f {
        U8 => c.take(1).map(|_| ()),
        U16 => c.u16().map(|_| ()),
        U32 => c.u32().map(|_| ()),
        U64 => c.u64().map(|_| ()),
        Str => c.string().map(|_| ()),
        Bytes32 => c.bytes32().map(|_| ()),
        Bytes64 => {
            let n = usize::try_from(c.u64()?).ok()?;
            c.take(n).map(|_| ())
        }
        MapStrStr | MapU16U64 | ArrU64U64 => {
            let mut inner = Cursor::new(c.bytes32()?);
            while inner.remaining() > 0 {
                match f {
                    MapStrStr => {
                        inner.string()?;
                        inner.string()?;
                    }
                    MapU16U64 => {
                        inner.u16()?;
                        inner.u64()?;
                    }
                    _ => {
                        inner.u64()?;
                        inner.u64()?;
                    }
                }
            }
            Some(())
        }
        Rest => {
            c.rest();
            Some(())
        }
    }
}

/// Checks that every length prefix of a record body of type `opcode` fits in
/// the body (unknown opcodes pass: they are skipped, never parsed).
pub fn check_record(opcode: u8, body: &[u8]) -> Result<(), String> {
    let Some(fields) = layout(opcode) else {
        return Ok(());
    };
    let mut c = Cursor::new(body);
    for (k, f) in fields.iter().enumerate() {
        if field(&mut c, *f).is_none() {
            return Err(format!(
                "record type 0x{opcode:02x} of {} bytes: field {} is malformed (a length past the record's end, or bad UTF-8)",
                body.len(),
                k + 1
            ));
        }
    }
    Ok(())
}

/// A Schema record: (id, name, encoding, data).
pub fn parse_schema(body: &[u8]) -> Option<(u16, &str, &str, &[u8])> {
    let mut c = Cursor::new(body);
    let id = c.u16()?;
    let name = c.string()?;
    let encoding = c.string()?;
    let data = c.bytes32()?;
    Some((id, name, encoding, data))
}

/// A Channel record: (id, schema id, topic, message encoding).
pub fn parse_channel(body: &[u8]) -> Option<(u16, u16, &str, &str)> {
    let mut c = Cursor::new(body);
    let id = c.u16()?;
    let schema = c.u16()?;
    let topic = c.string()?;
    let encoding = c.string()?;
    Some((id, schema, topic, encoding))
}

/// A Message record: (channel id, log time, data).
pub fn parse_message(body: &[u8]) -> Option<(u16, u64, &[u8])> {
    let mut c = Cursor::new(body);
    let channel = c.u16()?;
    let _sequence = c.u32()?;
    let log_time = c.u64()?;
    let _publish_time = c.u64()?;
    Some((channel, log_time, c.rest()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema_body(name_len: u32) -> Vec<u8> {
        let mut b = 7u16.to_le_bytes().to_vec();
        b.extend(name_len.to_le_bytes());
        b.extend(b"sensor_msgs/msg/JointState");
        b.extend(7u32.to_le_bytes());
        b.extend(b"ros2msg");
        b.extend(3u32.to_le_bytes());
        b.extend(b"abc");
        b
    }

    #[test]
    fn accepts_good_and_rejects_long_lengths() {
        let good = schema_body(26);
        assert!(check_record(0x03, &good).is_ok());
        assert_eq!(
            parse_schema(&good),
            Some((7, "sensor_msgs/msg/JointState", "ros2msg", &b"abc"[..]))
        );
        for bad in [u32::MAX, 0x7FFF_FFFF, 1 << 20, 27 + 4 + 7 + 4 + 3 + 1] {
            let b = schema_body(bad);
            assert!(check_record(0x03, &b).is_err(), "{bad}");
            assert!(parse_schema(&b).is_none());
        }
        for n in 0..good.len() {
            assert!(check_record(0x03, &good[..n]).is_err(), "prefix {n}");
        }
        // a map whose inner string overruns the map
        let mut ch = 1u16.to_le_bytes().to_vec();
        ch.extend(7u16.to_le_bytes());
        ch.extend(2u32.to_le_bytes());
        ch.extend(b"/a");
        ch.extend(3u32.to_le_bytes());
        ch.extend(b"cdr");
        ch.extend(8u32.to_le_bytes()); // map of 8 bytes
        ch.extend(100u32.to_le_bytes()); // key claims 100
        ch.extend([0u8; 4]);
        assert!(check_record(0x04, &ch).is_err());
        assert!(check_record(0x42, &[1, 2, 3]).is_ok(), "unknown records pass");
    }
}
