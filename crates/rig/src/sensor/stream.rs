//! A byte stream of one sensor format into samples: [`StreamDecoder`]. Lines for the ASCII
//! formats (TSS1, `$PASHR`), packets for WitMotion; fixed buffers, no allocation per record.
//!
//! Bytes before the first record boundary of a serial stream (the input opened mid-record) are
//! skipped, not bad, when they do not start like a record (datagrams hold whole records:
//! [`StreamDecoder::for_datagrams`] skips nothing). After that every line that does not
//! decode, and every run of bytes outside a valid WitMotion packet, is one [`BadRecord`]. Valid
//! records that carry no sample (`$HEHDT` or any other NMEA sentence with a good checksum among
//! the PASHR, a WitMotion time or magnetic-field packet) are [`Decoded::Other`].

use super::witmotion::{self, PacketStream, StreamItem};
use super::{BadReason, BadRecord, SensorSample, SensorStatus, tss1};
use crate::nmea::{self, Sentence};
use format::{SensorFormat, SensorQuantities};

/// Longest line kept, bytes (NMEA's 82 and TSS1's 27 fit).
pub const MAX_LINE: usize = 96;

/// What the stream held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decoded {
    /// A sample.
    Sample(SensorSample),
    /// A record that did not decode.
    Bad(BadRecord),
    /// A valid record that carries no sample.
    Other,
}

/// The decoder of one format's byte stream.
#[derive(Debug, Clone)]
pub struct StreamDecoder {
    format: SensorFormat,
    line: [u8; MAX_LINE],
    len: usize,
    /// The current line has passed [`MAX_LINE`]: its length so far.
    overlong: Option<usize>,
    /// A record boundary has been seen (bytes before it may be a record's tail).
    synced: bool,
    packets: PacketStream,
    accel_mps2: [Option<f64>; 3],
    rate_rad_s: [Option<f64>; 3],
}

impl StreamDecoder {
    /// A decoder at the start of a stream of `format`.
    pub fn new(format: SensorFormat) -> StreamDecoder {
        StreamDecoder {
            format,
            line: [0; MAX_LINE],
            len: 0,
            overlong: None,
            synced: false,
            packets: PacketStream::new(),
            accel_mps2: [None; 3],
            rate_rad_s: [None; 3],
        }
    }

    /// A decoder of datagrams (UDP): each holds whole records, so nothing at the start is
    /// taken as the tail of a record sent before (every line counts from the first).
    pub fn for_datagrams(format: SensorFormat) -> StreamDecoder {
        StreamDecoder {
            synced: true,
            ..StreamDecoder::new(format)
        }
    }

    /// The format it decodes.
    pub fn format(&self) -> SensorFormat {
        self.format
    }

    /// Feeds bytes; `out` sees each record they complete, in order.
    pub fn push(&mut self, bytes: &[u8], out: &mut impl FnMut(Decoded)) {
        match self.format {
            SensorFormat::Witmotion => {
                for &b in bytes {
                    let mut item = None;
                    let mut second = None;
                    self.packets.push(b, &mut |i| {
                        if item.is_none() {
                            item = Some(i);
                        } else {
                            second = Some(i);
                        }
                    });
                    for i in [item, second].into_iter().flatten() {
                        out(self.packet(i));
                    }
                }
            }
            SensorFormat::Tss1 | SensorFormat::Pashr => {
                for &b in bytes {
                    self.line_byte(b, out);
                }
            }
        }
    }

    /// The end of a datagram (UDP): a line not ended by `<LF>` and a run of garbage end here.
    pub fn end_datagram(&mut self, out: &mut impl FnMut(Decoded)) {
        match self.format {
            SensorFormat::Witmotion => {
                if let Some(g) = self.packets.flush() {
                    out(self.packet(g));
                }
            }
            SensorFormat::Tss1 | SensorFormat::Pashr => {
                if self.len > 0 || self.overlong.is_some() {
                    self.end_line(out);
                }
            }
        }
    }

    fn line_byte(&mut self, b: u8, out: &mut impl FnMut(Decoded)) {
        if let Some(n) = &mut self.overlong {
            *n += 1;
        } else if self.len == MAX_LINE {
            self.overlong = Some(MAX_LINE + 1);
        } else {
            self.line[self.len] = b;
            self.len += 1;
        }
        if b == b'\n' {
            self.end_line(out);
        }
    }

    fn end_line(&mut self, out: &mut impl FnMut(Decoded)) {
        let start = match self.format {
            SensorFormat::Tss1 => b':',
            _ => b'$',
        };
        let line = &self.line[..self.len];
        let first = !self.synced;
        self.synced = true;
        let item = if let Some(n) = self.overlong.take() {
            Some(Decoded::Bad(BadRecord::with_len(
                BadReason::TooLong,
                line,
                n,
            )))
        } else if line.iter().all(u8::is_ascii_whitespace)
            || (first && line.first() != Some(&start))
        {
            // A blank line, or the tail of a record sent before the stream was opened.
            None
        } else {
            Some(match self.format {
                SensorFormat::Tss1 => decode_tss1(line),
                _ => decode_pashr(line),
            })
        };
        self.len = 0;
        if let Some(i) = item {
            out(i);
        }
    }

    fn packet(&mut self, item: StreamItem) -> Decoded {
        match item {
            StreamItem::Garbage { len, first } => {
                let first = &first[..len.min(first.len())];
                if self.synced {
                    Decoded::Bad(BadRecord::with_len(BadReason::Witmotion, first, len))
                } else {
                    // Before the first packet: the tail of one sent before the stream opened.
                    self.synced = true;
                    Decoded::Other
                }
            }
            StreamItem::Packet(p) => {
                self.synced = true;
                match p.kind {
                    witmotion::TYPE_ACCEL => {
                        self.accel_mps2 = p.xyz(witmotion::ACCEL_FULL_SCALE_MPS2).map(Some);
                        Decoded::Other
                    }
                    witmotion::TYPE_RATE => {
                        self.rate_rad_s = p
                            .xyz(witmotion::RATE_FULL_SCALE_DEG_S)
                            .map(|r| Some(r.to_radians()));
                        Decoded::Other
                    }
                    witmotion::TYPE_ANGLE => {
                        let [r, pi, y] =
                            p.xyz(witmotion::ANGLE_FULL_SCALE_DEG).map(f64::to_radians);
                        Decoded::Sample(SensorSample {
                            quantities: SensorQuantities {
                                roll_rad: Some(r),
                                pitch_rad: Some(pi),
                                heading_rad: Some(y),
                                heave_m: None,
                                accel_mps2: self.accel_mps2,
                                rate_rad_s: self.rate_rad_s,
                            },
                            sensor_time_s: None,
                            status: SensorStatus::None,
                        })
                    }
                    _ => Decoded::Other,
                }
            }
        }
    }
}

/// One TSS1 line (with its `<LF>`).
fn decode_tss1(line: &[u8]) -> Decoded {
    match tss1::Tss1::decode(line) {
        Ok(t) => Decoded::Sample(SensorSample {
            quantities: SensorQuantities {
                roll_rad: Some(t.roll_deg().to_radians()),
                pitch_rad: Some(t.pitch_deg().to_radians()),
                heading_rad: None,
                heave_m: Some(t.heave_m()),
                accel_mps2: [Some(t.sway_accel_mps2()), None, Some(t.heave_accel_mps2())],
                rate_rad_s: [None; 3],
            },
            sensor_time_s: None,
            status: SensorStatus::Tss1(t.status),
        }),
        Err(e) => Decoded::Bad(BadRecord::new(BadReason::Tss1(e), line)),
    }
}

/// One NMEA line: `$PASHR` a sample, any other sentence with a good checksum `Other` (checked
/// before parsing, so that other sentences cost no allocation).
fn decode_pashr(line: &[u8]) -> Decoded {
    let bad = || Decoded::Bad(BadRecord::new(BadReason::Pashr, line));
    let Ok(body) = nmea::checked_body(line) else {
        return bad();
    };
    if !body.starts_with(b"PASHR,") {
        return Decoded::Other;
    }
    match nmea::parse(line) {
        Ok(Sentence::Pashr(p)) => Decoded::Sample(SensorSample {
            quantities: SensorQuantities {
                roll_rad: Some(p.roll_deg.to_radians()),
                pitch_rad: Some(p.pitch_deg.to_radians()),
                heading_rad: Some(p.heading_deg.to_radians()),
                heave_m: Some(p.heave_m),
                accel_mps2: [None; 3],
                rate_rad_s: [None; 3],
            },
            sensor_time_s: Some(p.time.seconds_of_day()),
            status: SensorStatus::Pashr {
                aiding: p.aiding,
                imu: p.imu,
            },
        }),
        _ => bad(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::witmotion::{Packet, TYPE_ACCEL, TYPE_ANGLE, TYPE_RATE};
    use super::*;
    use proptest::prelude::*;

    // A datagram decoder counts a first line that is not a record as bad; a serial one skips
    // it as the tail of a record sent before it opened.
    #[test]
    fn datagrams_skip_nothing() {
        for (d, bad) in [
            (StreamDecoder::new(SensorFormat::Tss1), 0),
            (StreamDecoder::for_datagrams(SensorFormat::Tss1), 1),
        ] {
            let mut d = d;
            let mut n = 0;
            d.push(b"0325  0319\r\n", &mut |x| {
                n += usize::from(matches!(x, Decoded::Bad(_)))
            });
            assert_eq!(n, bad);
        }
    }

    fn decode(format: SensorFormat, bytes: &[u8]) -> Vec<Decoded> {
        let mut d = StreamDecoder::new(format);
        let mut v = Vec::new();
        d.push(bytes, &mut |x| v.push(x));
        d.end_datagram(&mut |x| v.push(x));
        v
    }

    fn samples(v: &[Decoded]) -> Vec<SensorSample> {
        v.iter()
            .filter_map(|d| match d {
                Decoded::Sample(s) => Some(*s),
                _ => None,
            })
            .collect()
    }

    fn bad(v: &[Decoded]) -> Vec<BadRecord> {
        v.iter()
            .filter_map(|d| match d {
                Decoded::Bad(b) => Some(*b),
                _ => None,
            })
            .collect()
    }

    // A stream opened mid-record: the tail is skipped; then NovAtel's example, a corrupt line,
    // an overlong one, a blank one and the example again.
    #[test]
    fn tss1_stream() {
        let ex = ":00FFCA -0003F-0325  0319\r\n";
        let long = "x".repeat(200);
        let text = format!("0325  0319\r\n{ex}:00FFCA -0003F-0325 0319\r\n{long}\r\n\r\n{ex}");
        let v = decode(SensorFormat::Tss1, text.as_bytes());
        let s = samples(&v);
        assert_eq!(s.len(), 2);
        let q = s[0].quantities;
        assert!((q.roll_rad.expect("roll") - (-3.25f64).to_radians()).abs() < 1e-15);
        assert!((q.pitch_rad.expect("pitch") - 3.19f64.to_radians()).abs() < 1e-15);
        assert_eq!(q.heave_m, Some(-0.03));
        assert_eq!(q.heading_rad, None);
        assert_eq!(s[0].status.to_log().as_deref(), Some("F"));
        let b = bad(&v);
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].reason, BadReason::Tss1(tss1::Tss1Error::Length(26)));
        assert!(
            b[0].hex().starts_with("3A 30 30 46 46 43 41"),
            "{}",
            b[0].hex()
        );
        assert_eq!((b[1].reason, b[1].len), (BadReason::TooLong, 202));
        assert!(b[1].hex().ends_with("..."));
    }

    // The PASHR the feed writes decodes to SI; a wrong checksum is bad; a $HEHDT is other.
    #[test]
    fn pashr_stream() {
        let p = nmea::Pashr {
            time: nmea::UtcTime::from_hms_milli(16, 30, 29, 250).expect("time"),
            heading_deg: 358.5,
            roll_deg: -1.25,
            pitch_deg: 0.5,
            heave_m: 0.12,
            roll_accuracy_deg: 0.01,
            pitch_accuracy_deg: 0.01,
            heading_accuracy_deg: 0.02,
            aiding: 1,
            imu: 1,
        };
        let mut buf = nmea::SentenceBuf::new();
        let line = p.write_to(&mut buf).expect("writes").to_vec();
        let mut wrong = line.clone();
        let n = wrong.len();
        wrong[n - 3] = if wrong[n - 3] == b'0' { b'1' } else { b'0' };
        let mut bytes = line.clone();
        bytes.extend_from_slice(&wrong);
        bytes.extend_from_slice(b"$HEHDT,358.50,T*14\r\n");
        bytes.extend_from_slice(&line);
        let v = decode(SensorFormat::Pashr, &bytes);
        let s = samples(&v);
        assert_eq!(s.len(), 2);
        let q = s[0].quantities;
        assert!((q.heading_rad.expect("heading") - 358.5f64.to_radians()).abs() < 1e-15);
        assert!((q.roll_rad.expect("roll") - (-1.25f64).to_radians()).abs() < 1e-15);
        assert_eq!(q.heave_m, Some(0.12));
        assert_eq!(s[0].sensor_time_s, Some(59_429.25));
        assert_eq!(s[0].status.to_log().as_deref(), Some("aiding 1, imu 1"));
        assert_eq!(bad(&v).len(), 1);
        assert_eq!(v.iter().filter(|d| matches!(d, Decoded::Other)).count(), 1);
    }

    // One sample per angle packet, with the latest acceleration and rate in SI.
    #[test]
    fn witmotion_stream() {
        let pk = |kind, values| Packet { kind, values }.encode();
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&pk(TYPE_ANGLE, [0x1000, 0, 0, 0])[4..]);
        bytes.extend_from_slice(&pk(TYPE_ACCEL, [0, 0, 0x0800, 0]));
        bytes.extend_from_slice(&pk(TYPE_RATE, [-1024, 0, 0, 0]));
        bytes.extend_from_slice(&pk(TYPE_ANGLE, [0x1000, -0x1000, 0x4000, 0]));
        bytes.extend_from_slice(b"garbage");
        bytes.extend_from_slice(&pk(TYPE_ANGLE, [0, 0, -0x4000, 0]));
        let v = decode(SensorFormat::Witmotion, &bytes);
        let s = samples(&v);
        assert_eq!(s.len(), 2, "{v:?}");
        let q = s[0].quantities;
        assert_eq!(q.roll_rad, Some(22.5f64.to_radians()));
        assert_eq!(q.pitch_rad, Some((-22.5f64).to_radians()));
        assert_eq!(q.heading_rad, Some(90f64.to_radians()));
        assert_eq!(q.accel_mps2, [Some(0.0), Some(0.0), Some(9.8)]);
        assert_eq!(q.rate_rad_s[0], Some((-62.5f64).to_radians()));
        assert_eq!(s[1].quantities.heading_rad, Some((-90f64).to_radians()));
        let b = bad(&v);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].bytes(), b"garbage");
    }

    proptest! {
        // The fuzz: arbitrary bytes, in arbitrary chunks, into every decoder: never a panic,
        // and a valid record after the garbage still decodes (after a line end for the line
        // formats).
        #[test]
        fn fuzz_every_decoder(
            junk in proptest::collection::vec(any::<u8>(), 0..300),
            cut in 0usize..300,
        ) {
            let tss = b"\n:00FFCA -0003F-0325  0319\r\n".to_vec();
            let mut pbuf = nmea::SentenceBuf::new();
            let pashr = nmea::Pashr {
                time: nmea::UtcTime::default(),
                heading_deg: 1.0, roll_deg: 0.0, pitch_deg: 0.0, heave_m: 0.0,
                roll_accuracy_deg: 0.0, pitch_accuracy_deg: 0.0, heading_accuracy_deg: 0.0,
                aiding: 0, imu: 1,
            };
            let mut p = b"\n".to_vec();
            p.extend_from_slice(pashr.write_to(&mut pbuf).expect("writes"));
            let mut w = Vec::new();
            for _ in 0..2 {
                w.extend_from_slice(&Packet { kind: TYPE_ANGLE, values: [1, 2, 3, 4] }.encode());
            }
            for (format, tail) in [
                (SensorFormat::Tss1, tss),
                (SensorFormat::Pashr, p),
                (SensorFormat::Witmotion, w),
            ] {
                let mut bytes = junk.clone();
                bytes.extend_from_slice(&tail);
                let mut d = StreamDecoder::new(format);
                let mut n = 0;
                let at = cut.min(bytes.len());
                let mut count = |x: Decoded| n += usize::from(matches!(x, Decoded::Sample(_)));
                d.push(&bytes[..at], &mut count);
                d.push(&bytes[at..], &mut count);
                d.end_datagram(&mut count);
                prop_assert!(n >= 1, "{format}: {:?}", bytes);
            }
        }
    }
}
