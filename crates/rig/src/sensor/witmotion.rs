//! WitMotion WT901 family (the common low-cost serial IMU): 11-byte binary packets, decoded
//! ([`Packet::decode`]), encoded ([`Packet::encode`]) and read from a byte stream that may hold
//! garbage ([`PacketStream`]), without allocation.
//!
//! # Packets
//!
//! | byte | 0 | 1 | 2-3 | 4-5 | 6-7 | 8-9 | 10 |
//! |---|---|---|---|---|---|---|---|
//! | | `0x55` | type | x | y | z | temperature or version | checksum |
//!
//! Each value is a little-endian two's-complement int16 (`(short)(H << 8 | L)`); the checksum
//! is the low byte of the sum of bytes 0..=9. Types read here:
//!
//! | type | content | scale |
//! |---|---|---|
//! | `0x51` | acceleration x, y, z | value / 32768 x 16 g (g = 9.8 m/s², as the datasheet states) |
//! | `0x52` | angular rate x, y, z | value / 32768 x 2000 deg/s |
//! | `0x53` | angle: roll (x), pitch (y), yaw (z) | value / 32768 x 180 deg |
//!
//! Other types (`0x50` time, `0x54` magnetic field, `0x59` quaternion, ...) with a valid
//! checksum are valid packets that carry no sample: skipped, not bad. Frame: x to the right, y
//! forward, z up with the module placed as the datasheet draws it; the angles are Z-Y-X Euler
//! angles (yaw about z, so positive counter-clockwise seen from above).
//!
//! Sources: WitMotion WT901 datasheet v20-0702, sections 5.1.2-5.1.4 (acceleration, angular
//! velocity and angle output: layout, formulas, checksum); WitMotion HWT905-TTL "Protocol"
//! (docs.wit-motion.com: the same packets, the signed-short note). The datasheets give the
//! formulas but no example packet: the tests check hand-worked packets against the formulas.

/// Bytes of one packet.
pub const PACKET_LEN: usize = 11;
/// The first byte of every packet.
pub const HEADER: u8 = 0x55;
/// Type of an acceleration packet.
pub const TYPE_ACCEL: u8 = 0x51;
/// Type of an angular-rate packet.
pub const TYPE_RATE: u8 = 0x52;
/// Type of an angle packet.
pub const TYPE_ANGLE: u8 = 0x53;
/// The gravity the datasheet scales acceleration by, m/s².
pub const G_MPS2: f64 = 9.8;
/// Full scale of acceleration, m/s² (16 g).
pub const ACCEL_FULL_SCALE_MPS2: f64 = 16.0 * G_MPS2;
/// Full scale of angular rate, deg/s.
pub const RATE_FULL_SCALE_DEG_S: f64 = 2000.0;
/// Full scale of angles, deg.
pub const ANGLE_FULL_SCALE_DEG: f64 = 180.0;

/// The checksum of a packet's first ten bytes: their sum, modulo 256.
pub fn checksum(first_ten: &[u8]) -> u8 {
    first_ten.iter().fold(0u8, |a, b| a.wrapping_add(*b))
}

/// Whether `t` is a type byte of the WT901 family's output packets (`0x50..=0x5F`).
pub fn is_type(t: u8) -> bool {
    (0x50..=0x5F).contains(&t)
}

/// One packet: its type and its four int16 values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// Type byte (`0x51` acceleration, `0x52` rate, `0x53` angle, ...).
    pub kind: u8,
    /// x, y, z and the fourth value (temperature or version), raw.
    pub values: [i16; 4],
}

/// Why 11 bytes are not a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketError {
    /// Not 11 bytes.
    Length(usize),
    /// Byte 0 is not `0x55`.
    Header,
    /// Byte 1 is not a type of the family.
    Type(u8),
    /// The checksum does not match.
    Checksum {
        /// The sum of the first ten bytes.
        computed: u8,
        /// The byte carried.
        given: u8,
    },
}

/// The int16 of `v` units of `full_scale` (rounded; a value beyond full scale is clamped, as
/// the sensor saturates).
pub fn to_raw(v: f64, full_scale: f64) -> i16 {
    let n = (v / full_scale * 32768.0).round();
    if n.is_nan() {
        0
    } else {
        n.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }
}

/// `raw` in units of `full_scale`.
pub fn from_raw(raw: i16, full_scale: f64) -> f64 {
    f64::from(raw) / 32768.0 * full_scale
}

impl Packet {
    /// Decodes exactly 11 bytes.
    pub fn decode(b: &[u8]) -> Result<Packet, PacketError> {
        if b.len() != PACKET_LEN {
            return Err(PacketError::Length(b.len()));
        }
        if b[0] != HEADER {
            return Err(PacketError::Header);
        }
        if !is_type(b[1]) {
            return Err(PacketError::Type(b[1]));
        }
        let computed = checksum(&b[..10]);
        if computed != b[10] {
            return Err(PacketError::Checksum {
                computed,
                given: b[10],
            });
        }
        let v = |i: usize| i16::from_le_bytes([b[2 + 2 * i], b[3 + 2 * i]]);
        Ok(Packet {
            kind: b[1],
            values: [v(0), v(1), v(2), v(3)],
        })
    }

    /// The packet's 11 bytes, checksum included.
    pub fn encode(&self) -> [u8; PACKET_LEN] {
        let mut b = [0u8; PACKET_LEN];
        b[0] = HEADER;
        b[1] = self.kind;
        for (i, v) in self.values.iter().enumerate() {
            b[2 + 2 * i..4 + 2 * i].copy_from_slice(&v.to_le_bytes());
        }
        b[10] = checksum(&b[..10]);
        b
    }

    /// x, y, z scaled by `full_scale`.
    pub fn xyz(&self, full_scale: f64) -> [f64; 3] {
        [0, 1, 2].map(|i| from_raw(self.values[i], full_scale))
    }
}

/// What a stream of bytes held, one step at a time ([`PacketStream::push`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamItem {
    /// A packet with a valid checksum.
    Packet(Packet),
    /// A run of bytes that belong to no valid packet, ended by the packet that follows it (or
    /// by [`PacketStream::flush`]): its length and first bytes.
    Garbage {
        /// Bytes in the run.
        len: usize,
        /// The first ones (up to [`super::BAD_BYTES_KEPT`]).
        first: [u8; super::BAD_BYTES_KEPT],
    },
}

/// Reads packets out of a byte stream: a packet is 11 bytes starting `0x55`, a type and a
/// valid checksum; a candidate that fails is given up one byte at a time (so a packet that
/// begins inside garbage, or inside a corrupt packet, is still found). Fixed buffers only.
#[derive(Debug, Clone)]
pub struct PacketStream {
    window: [u8; PACKET_LEN],
    filled: usize,
    garbage_len: usize,
    garbage: [u8; super::BAD_BYTES_KEPT],
}

impl Default for PacketStream {
    fn default() -> Self {
        PacketStream {
            window: [0; PACKET_LEN],
            filled: 0,
            garbage_len: 0,
            garbage: [0; super::BAD_BYTES_KEPT],
        }
    }
}

impl PacketStream {
    /// A stream at its start.
    pub fn new() -> PacketStream {
        PacketStream::default()
    }

    fn discard(&mut self, b: u8) {
        if self.garbage_len < self.garbage.len() {
            self.garbage[self.garbage_len] = b;
        }
        self.garbage_len += 1;
    }

    fn take_garbage(&mut self) -> Option<StreamItem> {
        (self.garbage_len > 0).then(|| {
            let item = StreamItem::Garbage {
                len: self.garbage_len,
                first: self.garbage,
            };
            self.garbage_len = 0;
            item
        })
    }

    /// Feeds one byte; calls `out` with a garbage run (if one ended) and then a packet, when
    /// this byte completes one.
    pub fn push(&mut self, b: u8, out: &mut impl FnMut(StreamItem)) {
        self.window[self.filled] = b;
        self.filled += 1;
        loop {
            // Drop bytes from the front until the window starts like a packet.
            let ok_start = match self.filled {
                0 => true,
                1 => self.window[0] == HEADER,
                _ => self.window[0] == HEADER && is_type(self.window[1]),
            };
            if !ok_start {
                self.shift();
                continue;
            }
            if self.filled < PACKET_LEN {
                return;
            }
            match Packet::decode(&self.window) {
                Ok(p) => {
                    if let Some(g) = self.take_garbage() {
                        out(g);
                    }
                    out(StreamItem::Packet(p));
                    self.filled = 0;
                    return;
                }
                Err(_) => self.shift(),
            }
        }
    }

    /// Gives up the window's first byte as garbage.
    fn shift(&mut self) {
        let b = self.window[0];
        self.discard(b);
        self.window.copy_within(1..self.filled, 0);
        self.filled -= 1;
    }

    /// Ends a garbage run now (bytes held as a possible packet start stay held).
    pub fn flush(&mut self) -> Option<StreamItem> {
        self.take_garbage()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    // Hand-worked from the datasheet's formulas: roll 0x1000 = 4096 -> 4096/32768*180 =
    // 22.5 deg, pitch 0xF000 = -4096 -> -22.5 deg, yaw 0x4000 = 16384 -> 90 deg; bytes
    // 55 53 00 10 00 F0 00 40 00 00, sum 0x55+0x53+0x10+0xF0+0x40 = 0x1E8 -> checksum E8.
    #[test]
    fn angle_packet_by_hand() {
        let b = [
            0x55, 0x53, 0x00, 0x10, 0x00, 0xF0, 0x00, 0x40, 0x00, 0x00, 0xE8,
        ];
        let p = Packet::decode(&b).expect("valid");
        assert_eq!(p.kind, TYPE_ANGLE);
        assert_eq!(p.xyz(ANGLE_FULL_SCALE_DEG), [22.5, -22.5, 90.0]);
        assert_eq!(p.encode(), b);
        let mut bad = b;
        bad[10] = 0xE9;
        assert_eq!(
            Packet::decode(&bad),
            Err(PacketError::Checksum {
                computed: 0xE8,
                given: 0xE9
            })
        );
    }

    // Acceleration 0x0800 = 2048 -> 2048/32768*16 g = 1 g = 9.8 m/s²; rate 0xFC00 = -1024 ->
    // -1024/32768*2000 = -62.5 deg/s.
    #[test]
    fn accel_and_rate_by_hand() {
        let a = Packet {
            kind: TYPE_ACCEL,
            values: [0, 0, 0x0800, 2500],
        };
        assert_eq!(a.xyz(ACCEL_FULL_SCALE_MPS2), [0.0, 0.0, 9.8]);
        let b = a.encode();
        assert_eq!(&b[..10], &[0x55, 0x51, 0, 0, 0, 0, 0x00, 0x08, 0xC4, 0x09]);
        // 0x55+0x51+0x08+0xC4+0x09 = 0x17B.
        assert_eq!(b[10], 0x7B);
        let r = Packet {
            kind: TYPE_RATE,
            values: [-1024, 0, 0, 0],
        };
        assert_eq!(r.xyz(RATE_FULL_SCALE_DEG_S)[0], -62.5);
        assert_eq!(to_raw(-62.5, RATE_FULL_SCALE_DEG_S), -1024);
        assert_eq!(to_raw(1e9, ANGLE_FULL_SCALE_DEG), i16::MAX);
        assert_eq!(to_raw(f64::NAN, ANGLE_FULL_SCALE_DEG), 0);
    }

    fn collect(bytes: &[u8]) -> Vec<StreamItem> {
        let mut s = PacketStream::new();
        let mut v = Vec::new();
        for &b in bytes {
            s.push(b, &mut |i| v.push(i));
        }
        v.extend(s.flush());
        v
    }

    // Garbage, a packet cut short by another packet's start, a corrupt packet and a good one:
    // every good packet is found, the rest is garbage runs.
    #[test]
    fn stream_resynchronises() {
        let good = Packet {
            kind: TYPE_ANGLE,
            values: [1, 2, 3, 4],
        }
        .encode();
        let mut bytes = vec![0x00, 0x55, 0x55, 0xFF];
        bytes.extend_from_slice(&good);
        let mut corrupt = good;
        corrupt[4] ^= 0x40;
        bytes.extend_from_slice(&corrupt);
        bytes.extend_from_slice(&good[..5]);
        bytes.extend_from_slice(&good);
        let items = collect(&bytes);
        let packets = items
            .iter()
            .filter(|i| matches!(i, StreamItem::Packet(_)))
            .count();
        assert_eq!(packets, 2, "{items:?}");
        let garbage: usize = items
            .iter()
            .map(|i| match i {
                StreamItem::Garbage { len, .. } => *len,
                StreamItem::Packet(_) => 0,
            })
            .sum();
        assert_eq!(garbage, 4 + 11 + 5);
        assert!(matches!(items[0], StreamItem::Garbage { len: 4, .. }));
    }

    proptest! {
        #[test]
        fn round_trip(kind in 0x50u8..=0x5F, v in any::<[i16; 4]>()) {
            let p = Packet { kind, values: v };
            prop_assert_eq!(Packet::decode(&p.encode()), Ok(p));
        }

        // Packets between arbitrary garbage: every packet comes out unless the garbage
        // happens to end in a prefix that swallows it, and every byte is either in a packet
        // or counted as garbage.
        #[test]
        fn garbage_is_counted(
            junk in proptest::collection::vec(any::<u8>(), 0..64),
            v in any::<[i16; 4]>(),
        ) {
            let p = Packet { kind: TYPE_ANGLE, values: v }.encode();
            let mut bytes = junk.clone();
            bytes.extend_from_slice(&p);
            bytes.extend_from_slice(&p);
            let items = collect(&bytes);
            let mut seen = 0;
            for i in &items {
                seen += match i {
                    StreamItem::Packet(_) => PACKET_LEN,
                    StreamItem::Garbage { len, .. } => *len,
                };
            }
            // Bytes still held as a packet start are the only ones not accounted for.
            prop_assert!(seen <= bytes.len() && bytes.len() - seen < PACKET_LEN);
            let packets = items.iter().filter(|i| matches!(i, StreamItem::Packet(_))).count();
            prop_assert!(packets >= 1);
        }
    }
}
