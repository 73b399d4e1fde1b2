//! TSS1 (Teledyne TSS; the heave, roll and pitch record most motion reference units emit): a
//! fixed 27-byte ASCII record, decoded ([`Tss1::decode`]) and encoded ([`Tss1::encode`]) without
//! allocation.
//!
//! # Layout
//!
//! `:aabbbb shhhhxsrrrr spppp<CR><LF>`, byte offsets:
//!
//! | bytes | field | encoding | resolution | SI |
//! |---|---|---|---|---|
//! | 0 | `:` | start | | |
//! | 1-2 | `aa` sway acceleration | 2 hex digits, unsigned, 0..=255 | 0.03835 m/s² | 0 ..= 9.78 m/s² |
//! | 3-6 | `bbbb` heave acceleration | 4 hex digits, 16-bit two's complement | 0.000625 m/s² | -20.48 ..= +20.48 m/s², positive up |
//! | 7 | space | | | |
//! | 8 | heave sign | space (+) or `-` | | |
//! | 9-12 | `hhhh` heave | 4 decimal digits | 0.01 m | -99.99 ..= +99.99 m, positive up |
//! | 13 | `x` status | `U u G g H h F f` | | |
//! | 14 | roll sign | space or `-` | | |
//! | 15-18 | `rrrr` roll | 4 decimal digits | 0.01 deg | positive port up |
//! | 19 | space | | | |
//! | 20 | pitch sign | space or `-` | | |
//! | 21-24 | `pppp` pitch | 4 decimal digits | 0.01 deg | positive bow up |
//! | 25-26 | `<CR><LF>` | | | |
//!
//! Status: `U` unaided, stable; `u` unaided, unstable; `G`/`g` speed (GNSS) aided; `H`/`h`
//! heading aided; `F`/`f` fully aided (upper case settled, lower case settling).
//!
//! Sources: Norwegian Subsea, "TSS1" protocol description
//! (support.norwegian-subsea.no/api-documentation/tss1: the layout, resolutions, signs and
//! status letters); NovAtel OEM7 SPAN log TSS1 (docs.novatel.com/OEM7/Content/SPAN_Logs/TSS1.htm:
//! the example `:00FFCA -0003F-0325  0319`); Applanix POS MV table 22 "TSS1 Output Format" as
//! quoted in NOAA PSL's `MRU_POSMV.txt` (the example `:090048  0013F-0067  0035`).
//!
//! Strict: exactly this layout, digits where digits go (hexadecimal in either case), a sign of
//! space or `-`, a status letter of the eight, `<CR><LF>` at the end; anything else is a
//! [`Tss1Error`].

use std::fmt;

/// Bytes of one record, `:` to `<LF>`.
pub const RECORD_LEN: usize = 27;
/// Sway acceleration per bit, m/s².
pub const SWAY_ACCEL_MPS2_PER_BIT: f64 = 0.038_35;
/// Heave acceleration per bit, m/s².
pub const HEAVE_ACCEL_MPS2_PER_BIT: f64 = 0.000_625;
/// Heave per unit, m.
pub const HEAVE_M_PER_UNIT: f64 = 0.01;
/// Roll and pitch per unit, deg.
pub const ANGLE_DEG_PER_UNIT: f64 = 0.01;
/// Largest magnitude of a signed decimal field (four digits).
pub const MAX_DECIMAL: i16 = 9999;

/// TSS1's status letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tss1Status {
    /// `U`: unaided, stable data.
    Unaided,
    /// `u`: unaided, unstable data.
    UnaidedSettling,
    /// `G`: speed aided, stable data.
    SpeedAided,
    /// `g`: speed aided, unstable data.
    SpeedAidedSettling,
    /// `H`: heading aided, stable data.
    HeadingAided,
    /// `h`: heading aided, unstable data.
    HeadingAidedSettling,
    /// `F`: fully aided, stable data.
    #[default]
    FullyAided,
    /// `f`: fully aided, unstable data.
    FullyAidedSettling,
}

impl Tss1Status {
    /// Every status, in the order of the letters `U u G g H h F f`.
    pub const ALL: [Tss1Status; 8] = [
        Tss1Status::Unaided,
        Tss1Status::UnaidedSettling,
        Tss1Status::SpeedAided,
        Tss1Status::SpeedAidedSettling,
        Tss1Status::HeadingAided,
        Tss1Status::HeadingAidedSettling,
        Tss1Status::FullyAided,
        Tss1Status::FullyAidedSettling,
    ];

    /// Its letter.
    pub fn letter(self) -> u8 {
        b"UuGgHhFf"[self as usize]
    }

    /// The status of a letter.
    pub fn from_letter(b: u8) -> Option<Tss1Status> {
        Tss1Status::ALL.into_iter().find(|s| s.letter() == b)
    }
}

/// Why a TSS1 record was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tss1Error {
    /// Not 27 bytes, `:` to `<CR><LF>`.
    Length(usize),
    /// Byte 0 is not `:`.
    Start,
    /// A field does not read (its name).
    Field(&'static str),
    /// The record does not end in `<CR><LF>`.
    End,
}

impl fmt::Display for Tss1Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tss1Error::Length(n) => write!(f, "{n} bytes, not {RECORD_LEN}"),
            Tss1Error::Start => f.write_str("does not start with `:`"),
            Tss1Error::Field(name) => write!(f, "{name} does not read"),
            Tss1Error::End => f.write_str("does not end in CR LF"),
        }
    }
}

/// A value the record cannot carry.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("TSS1 {field} = {value} is out of range {min} ..= {max} (or not finite)")]
pub struct Tss1RangeError {
    /// The field.
    pub field: &'static str,
    /// Its value, SI (deg for angles).
    pub value: f64,
    /// Smallest value carried.
    pub min: f64,
    /// Largest value carried.
    pub max: f64,
}

/// One TSS1 record as its integer fields (so that encoding and decoding are exact inverses).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tss1 {
    /// Sway acceleration, bits of [`SWAY_ACCEL_MPS2_PER_BIT`].
    pub sway_accel_bits: u8,
    /// Heave acceleration, bits of [`HEAVE_ACCEL_MPS2_PER_BIT`], positive up.
    pub heave_accel_bits: i16,
    /// Heave, cm, positive up (-9999..=9999).
    pub heave_cm: i16,
    /// Status.
    pub status: Tss1Status,
    /// Roll, 0.01 deg, positive port up (-9999..=9999).
    pub roll_cdeg: i16,
    /// Pitch, 0.01 deg, positive bow up (-9999..=9999).
    pub pitch_cdeg: i16,
}

fn hex(b: u8) -> Option<u16> {
    (b as char).to_digit(16).map(|d| d as u16)
}

fn decimal(sign: u8, digits: &[u8], name: &'static str) -> Result<i16, Tss1Error> {
    let mut v: i16 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return Err(Tss1Error::Field(name));
        }
        v = v * 10 + i16::from(d - b'0');
    }
    match sign {
        b' ' => Ok(v),
        b'-' => Ok(-v),
        _ => Err(Tss1Error::Field(name)),
    }
}

/// A rounded SI value in units of `per_unit`, within `±max_units`, else the range error.
fn units(
    field: &'static str,
    v: f64,
    per_unit: f64,
    lo: i32,
    hi: i32,
) -> Result<i32, Tss1RangeError> {
    let n = (v / per_unit).round();
    if n.is_finite() && n >= f64::from(lo) && n <= f64::from(hi) {
        Ok(n as i32)
    } else {
        Err(Tss1RangeError {
            field,
            value: v,
            min: f64::from(lo) * per_unit,
            max: f64::from(hi) * per_unit,
        })
    }
}

impl Tss1 {
    /// Decodes one record: exactly [`RECORD_LEN`] bytes, `:` to `<CR><LF>`.
    pub fn decode(r: &[u8]) -> Result<Tss1, Tss1Error> {
        if r.len() != RECORD_LEN {
            return Err(Tss1Error::Length(r.len()));
        }
        if r[0] != b':' {
            return Err(Tss1Error::Start);
        }
        if &r[25..27] != b"\r\n" {
            return Err(Tss1Error::End);
        }
        let sway = match (hex(r[1]), hex(r[2])) {
            (Some(h), Some(l)) => (h << 4 | l) as u8,
            _ => return Err(Tss1Error::Field("sway acceleration")),
        };
        let mut acc: u16 = 0;
        for &b in &r[3..7] {
            acc = acc << 4 | hex(b).ok_or(Tss1Error::Field("heave acceleration"))?;
        }
        if r[7] != b' ' {
            return Err(Tss1Error::Field("space after the accelerations"));
        }
        if r[19] != b' ' {
            return Err(Tss1Error::Field("space after roll"));
        }
        Ok(Tss1 {
            sway_accel_bits: sway,
            heave_accel_bits: acc as i16,
            heave_cm: decimal(r[8], &r[9..13], "heave")?,
            status: Tss1Status::from_letter(r[13]).ok_or(Tss1Error::Field("status"))?,
            roll_cdeg: decimal(r[14], &r[15..19], "roll")?,
            pitch_cdeg: decimal(r[20], &r[21..25], "pitch")?,
        })
    }

    /// Encodes the record (fields out of their range are clamped to it: `from_si` refuses them
    /// first).
    pub fn encode(&self) -> [u8; RECORD_LEN] {
        const HEX: &[u8; 16] = b"0123456789ABCDEF";
        let mut r = [b' '; RECORD_LEN];
        r[0] = b':';
        r[1] = HEX[usize::from(self.sway_accel_bits >> 4)];
        r[2] = HEX[usize::from(self.sway_accel_bits & 0xF)];
        let acc = self.heave_accel_bits as u16;
        for k in 0..4 {
            r[3 + k] = HEX[usize::from(acc >> (12 - 4 * k) & 0xF)];
        }
        let mut signed = |at: usize, v: i16| {
            let v = v.clamp(-MAX_DECIMAL, MAX_DECIMAL);
            r[at] = if v < 0 { b'-' } else { b' ' };
            let mut a = v.unsigned_abs();
            for k in (0..4).rev() {
                r[at + 1 + k] = b'0' + (a % 10) as u8;
                a /= 10;
            }
        };
        signed(8, self.heave_cm);
        signed(14, self.roll_cdeg);
        signed(20, self.pitch_cdeg);
        r[13] = self.status.letter();
        r[25] = b'\r';
        r[26] = b'\n';
        r
    }

    /// The record for SI values, rounded to the record's resolution: sway acceleration
    /// (0 ..= 9.78 m/s²), heave acceleration (m/s², up), heave (m, up), roll and pitch (deg,
    /// port up, bow up). A value the record cannot carry (or not finite) is refused.
    pub fn from_si(
        sway_accel_mps2: f64,
        heave_accel_mps2: f64,
        heave_m: f64,
        status: Tss1Status,
        roll_deg: f64,
        pitch_deg: f64,
    ) -> Result<Tss1, Tss1RangeError> {
        let d = i32::from(MAX_DECIMAL);
        Ok(Tss1 {
            sway_accel_bits: units(
                "sway acceleration",
                sway_accel_mps2,
                SWAY_ACCEL_MPS2_PER_BIT,
                0,
                255,
            )? as u8,
            heave_accel_bits: units(
                "heave acceleration",
                heave_accel_mps2,
                HEAVE_ACCEL_MPS2_PER_BIT,
                i32::from(i16::MIN),
                i32::from(i16::MAX),
            )? as i16,
            heave_cm: units("heave", heave_m, HEAVE_M_PER_UNIT, -d, d)? as i16,
            status,
            roll_cdeg: units("roll", roll_deg, ANGLE_DEG_PER_UNIT, -d, d)? as i16,
            pitch_cdeg: units("pitch", pitch_deg, ANGLE_DEG_PER_UNIT, -d, d)? as i16,
        })
    }

    /// Sway acceleration, m/s².
    pub fn sway_accel_mps2(&self) -> f64 {
        f64::from(self.sway_accel_bits) * SWAY_ACCEL_MPS2_PER_BIT
    }

    /// Heave acceleration, m/s², positive up.
    pub fn heave_accel_mps2(&self) -> f64 {
        f64::from(self.heave_accel_bits) * HEAVE_ACCEL_MPS2_PER_BIT
    }

    /// Heave, m, positive up.
    pub fn heave_m(&self) -> f64 {
        f64::from(self.heave_cm) * HEAVE_M_PER_UNIT
    }

    /// Roll, deg, positive port up.
    pub fn roll_deg(&self) -> f64 {
        f64::from(self.roll_cdeg) * ANGLE_DEG_PER_UNIT
    }

    /// Pitch, deg, positive bow up.
    pub fn pitch_deg(&self) -> f64 {
        f64::from(self.pitch_cdeg) * ANGLE_DEG_PER_UNIT
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    // NovAtel's published example `:00FFCA -0003F-0325  0319`: no sway acceleration, heave
    // acceleration FFCA = -54 bits = -0.03375 m/s², heave -3 cm, fully aided, roll -3.25 deg,
    // pitch +3.19 deg (NovAtel's table: "XX 00", "AAAA FFCA", "M -", "HHHH 0003", "Q F",
    // "RRRR 0325" with "-", "PPPP 0319" with a space).
    #[test]
    fn novatel_example() {
        let t = Tss1::decode(b":00FFCA -0003F-0325  0319\r\n").expect("decodes");
        assert_eq!(
            t,
            Tss1 {
                sway_accel_bits: 0,
                heave_accel_bits: -54,
                heave_cm: -3,
                status: Tss1Status::FullyAided,
                roll_cdeg: -325,
                pitch_cdeg: 319,
            }
        );
        assert!((t.heave_accel_mps2() + 0.033_75).abs() < 1e-15);
        assert!((t.heave_m() + 0.03).abs() < 1e-15);
        assert!((t.roll_deg() + 3.25).abs() < 1e-12);
        assert!((t.pitch_deg() - 3.19).abs() < 1e-12);
        assert_eq!(&t.encode(), b":00FFCA -0003F-0325  0319\r\n");
    }

    // Applanix POS MV's example as NOAA PSL quotes it, `:090048 0013F-0067 0035` (the web
    // page collapsed the runs of spaces; the fixed layout puts a space delimiter and a space
    // sign before heave and pitch): horizontal acceleration 09 = 9 x 0.03835 = 0.34515 m/s²,
    // vertical 0x0048 = 72 x 0.000625 = 0.045 m/s², heave +13 cm, F, roll -0.67, pitch +0.35.
    #[test]
    fn pos_mv_example() {
        let t = Tss1::decode(b":090048  0013F-0067  0035\r\n").expect("decodes");
        assert_eq!(t.sway_accel_bits, 9);
        assert!((t.sway_accel_mps2() - 0.345_15).abs() < 1e-15);
        assert!((t.heave_accel_mps2() - 0.045).abs() < 1e-15);
        assert_eq!((t.heave_cm, t.roll_cdeg, t.pitch_cdeg), (13, -67, 35));
        assert_eq!(t.status.letter(), b'F');
    }

    #[test]
    fn refusals() {
        let good = *b":00FFCA -0003F-0325  0319\r\n";
        assert_eq!(Tss1::decode(&good[..26]), Err(Tss1Error::Length(26)));
        let with = |i: usize, b: u8| {
            let mut r = good;
            r[i] = b;
            Tss1::decode(&r)
        };
        assert_eq!(with(0, b';'), Err(Tss1Error::Start));
        assert_eq!(with(1, b'G'), Err(Tss1Error::Field("sway acceleration")));
        assert_eq!(with(6, b'x'), Err(Tss1Error::Field("heave acceleration")));
        assert_eq!(with(8, b'+'), Err(Tss1Error::Field("heave")));
        assert_eq!(with(10, b'a'), Err(Tss1Error::Field("heave")));
        assert_eq!(with(13, b'X'), Err(Tss1Error::Field("status")));
        assert_eq!(with(19, b'0'), Err(Tss1Error::Field("space after roll")));
        assert_eq!(with(25, b'\n'), Err(Tss1Error::End));
        // Lower-case hexadecimal reads as upper case.
        assert_eq!(with(6, b'a').map(|t| t.heave_accel_bits), Ok(-54));
        for s in Tss1Status::ALL {
            assert_eq!(with(13, s.letter()).map(|t| t.status), Ok(s));
        }
    }

    #[test]
    fn from_si_rounds_and_refuses() {
        let t = Tss1::from_si(0.0, -0.03375, -0.03, Tss1Status::FullyAided, -3.25, 3.19)
            .expect("in range");
        assert_eq!(&t.encode(), b":00FFCA -0003F-0325  0319\r\n");
        assert!(Tss1::from_si(0.0, 0.0, 0.0, Tss1Status::Unaided, 100.0, 0.0).is_err());
        assert!(Tss1::from_si(-0.1, 0.0, 0.0, Tss1Status::Unaided, 0.0, 0.0).is_err());
        assert!(Tss1::from_si(0.0, 21.0, 0.0, Tss1Status::Unaided, 0.0, 0.0).is_err());
        assert!(Tss1::from_si(0.0, 0.0, f64::NAN, Tss1Status::Unaided, 0.0, 0.0).is_err());
        let e = Tss1::from_si(0.0, 0.0, 0.0, Tss1Status::Unaided, 0.0, -99.995)
            .expect_err("rounds past -99.99");
        assert_eq!(e.field, "pitch");
    }

    fn status() -> impl Strategy<Value = Tss1Status> {
        (0usize..8).prop_map(|i| Tss1Status::ALL[i])
    }

    proptest! {
        // Every record encodes to 27 bytes that decode to itself.
        #[test]
        fn round_trip(
            sway in any::<u8>(),
            acc in any::<i16>(),
            heave in -9999i16..=9999,
            s in status(),
            roll in -9999i16..=9999,
            pitch in -9999i16..=9999,
        ) {
            let t = Tss1 {
                sway_accel_bits: sway,
                heave_accel_bits: acc,
                heave_cm: heave,
                status: s,
                roll_cdeg: roll,
                pitch_cdeg: pitch,
            };
            let r = t.encode();
            prop_assert_eq!(Tss1::decode(&r), Ok(t));
        }

        // Any bytes: a verdict, never a panic.
        #[test]
        fn any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
            let _ = Tss1::decode(&bytes);
        }
    }
}
