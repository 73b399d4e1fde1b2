//! Codec tests: the CRC against an independent bitwise derivation and the catalogue check value,
//! exact line bytes, round trips, rejection of damaged lines, and no panics on arbitrary bytes.

use super::*;
use proptest::prelude::*;

/// CRC-16/MCRF4XX bit by bit: reflected polynomial 0x8408, init 0xFFFF, no final XOR.
fn crc_bitwise(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0x8408
            } else {
                crc >> 1
            };
        }
    }
    crc
}

fn line_of(buf: &[u8]) -> &[u8] {
    // Strip the terminating LF, as the assembler does.
    &buf[..buf.len() - 1]
}

#[test]
fn crc_is_klippers_crc16() {
    // Catalogue check value of CRC-16/MCRF4XX.
    assert_eq!(crc16(b"123456789"), 0x6F91);
    assert_eq!(crc_bitwise(b"123456789"), 0x6F91);
    assert_eq!(crc16(b""), 0xFFFF);
}

#[test]
fn exact_bytes_of_a_move_to_frame() {
    let mut buf = [0u8; MAX_LINE];
    let cmd = Command::MoveTo([
        AxisMove {
            target_usteps: 160_000,
            rate_usteps_per_s: 12_800,
        },
        AxisMove {
            target_usteps: -30,
            rate_usteps_per_s: 0,
        },
    ]);
    let n = encode_command(0x1F, &cmd, &mut buf).expect("fits");
    let body = b">1F MV 160000 12800 -30 0";
    let expected = format!(
        "{}*{:04X}\n",
        core::str::from_utf8(body).expect("ascii"),
        crc_bitwise(body)
    );
    assert_eq!(&buf[..n], expected.as_bytes());
    assert_eq!(decode_command(line_of(&buf[..n])), Ok((0x1F, cmd)));
}

#[test]
fn exact_bytes_of_replies() {
    let mut buf = [0u8; MAX_LINE];
    let n = encode_reply(
        None,
        &Reply::Error {
            code: ErrorCode::Checksum,
            axis: 0,
        },
        &mut buf,
    )
    .expect("fits");
    let body = b"<-- ER 01 0";
    assert_eq!(&buf[..body.len()], body);
    assert_eq!(
        decode_reply(line_of(&buf[..n])),
        Ok((
            None,
            Reply::Error {
                code: ErrorCode::Checksum,
                axis: 0
            }
        ))
    );
    let fb = Feedback {
        positions_usteps: [5, -7],
        status: [AxisStatus(0x03), AxisStatus(0x41)],
    };
    let n = encode_reply(Some(0xA0), &Reply::Position(fb), &mut buf).expect("fits");
    assert_eq!(&buf[..n - 6], b"<A0 P 5 -7 03 41");
}

#[test]
fn a_bad_checksum_is_rejected_and_the_next_line_decodes() {
    let mut buf = [0u8; MAX_LINE];
    let n = encode_command(3, &Command::Query, &mut buf).expect("fits");
    let mut stream = Vec::new();
    stream.extend_from_slice(b"\x00\xffnoise");
    let mut bad = buf[..n].to_vec();
    bad[5] ^= 0x01; // "QP" -> "QQ"
    stream.extend_from_slice(&bad);
    stream.extend_from_slice(b">12 QP*"); // cut line, then a good one
    stream.extend_from_slice(&buf[..n]);
    let mut asm = LineAssembler::new();
    let mut good = Vec::new();
    let mut errors = Vec::new();
    for &b in &stream {
        match asm.push(b) {
            Assembled::Line(l) => match decode_command(l) {
                Ok(x) => good.push(x),
                Err(e) => errors.push(e),
            },
            Assembled::Dropped(e) => errors.push(e),
            Assembled::Pending => {}
        }
    }
    assert_eq!(good, vec![(3, Command::Query)]);
    assert!(matches!(errors[0], DecodeError::Garbage));
    assert!(
        errors
            .iter()
            .any(|e| matches!(e, DecodeError::Checksum { .. }))
    );
}

#[test]
fn over_long_lines_are_dropped() {
    let mut asm = LineAssembler::new();
    let mut seen = Vec::new();
    for &b in [b'>'].iter().chain([b'1'; 200].iter()).chain(b"\n") {
        if let Assembled::Dropped(e) = asm.push(b) {
            seen.push(e);
        }
    }
    assert_eq!(seen, vec![DecodeError::TooLong]);
}

fn arb_slot() -> impl Strategy<Value = AxisSlot> {
    prop_oneof![Just(AxisSlot::One), Just(AxisSlot::Two)]
}

fn arb_command() -> impl Strategy<Value = Command> {
    let mv = (any::<i32>(), any::<u32>()).prop_map(|(t, r)| AxisMove {
        target_usteps: t,
        rate_usteps_per_s: r,
    });
    prop_oneof![
        Just(Command::Identify),
        Just(Command::Query),
        Just(Command::Stop),
        Just(Command::EmergencyStop),
        any::<bool>().prop_map(Command::Enable),
        (arb_slot(), any::<u32>()).prop_map(|(axis, r)| Command::Home {
            axis,
            rate_usteps_per_s: r
        }),
        (
            arb_slot(),
            any::<i32>(),
            any::<i32>(),
            any::<u32>(),
            any::<bool>()
        )
            .prop_map(|(axis, a, b, r, cont)| Command::ConfigureAxis {
                axis,
                travel: if cont {
                    WireTravel::Continuous
                } else {
                    WireTravel::Limited {
                        min_usteps: a.min(b),
                        max_usteps: a.max(b),
                    }
                },
                max_rate_usteps_per_s: r
            }),
        (mv.clone(), mv).prop_map(|(a, b)| Command::MoveTo([a, b])),
    ]
}

fn arb_reply() -> impl Strategy<Value = Reply> {
    prop_oneof![
        Just(Reply::Ok),
        (any::<u16>(), any::<u8>(), "[A-Za-z0-9._-]{1,16}").prop_map(|(p, a, n)| {
            Reply::Identity(Identity::new(p, a, &n).expect("valid name"))
        }),
        (any::<[i32; 2]>(), any::<[u8; 2]>()).prop_map(|(p, s)| Reply::Position(Feedback {
            positions_usteps: p,
            status: [AxisStatus(s[0]), AxisStatus(s[1])],
        })),
        (1u8..100, 0u8..3).prop_map(|(c, axis)| Reply::Error {
            code: ErrorCode::from_number(c),
            axis
        }),
    ]
}

fn decode_stream_commands(bytes: &[u8]) -> Vec<(u8, Command)> {
    let mut asm = LineAssembler::new();
    let mut out = Vec::new();
    for &b in bytes {
        if let Assembled::Line(l) = asm.push(b) {
            out.extend(decode_command(l).ok());
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn commands_round_trip(seq in any::<u8>(), cmd in arb_command()) {
        let mut buf = [0u8; MAX_LINE];
        let n = encode_command(seq, &cmd, &mut buf).expect("a MAX_LINE buffer always fits");
        prop_assert!(n <= MAX_LINE);
        prop_assert_eq!(buf[n - 1], b'\n');
        prop_assert_eq!(decode_stream_commands(&buf[..n]), vec![(seq, cmd)]);
    }

    #[test]
    fn replies_round_trip(seq in prop::option::of(any::<u8>()), reply in arb_reply()) {
        let mut buf = [0u8; MAX_LINE];
        let n = encode_reply(seq, &reply, &mut buf).expect("fits");
        prop_assert_eq!(decode_reply(line_of(&buf[..n])), Ok((seq, reply)));
    }

    #[test]
    fn crc_matches_the_bitwise_derivation(bytes in prop::collection::vec(any::<u8>(), 0..100)) {
        prop_assert_eq!(crc16(&bytes), crc_bitwise(&bytes));
    }

    /// Any single-bit error in a line is detected (the line never decodes, to anything).
    #[test]
    fn single_bit_errors_are_rejected(seq in any::<u8>(), cmd in arb_command(), pos in any::<prop::sample::Index>(), bit in 0u8..8) {
        let mut buf = [0u8; MAX_LINE];
        let n = encode_command(seq, &cmd, &mut buf).expect("fits");
        let i = pos.index(n - 1); // leave the terminator
        buf[i] ^= 1 << bit;
        let mut stream = buf[..n].to_vec();
        stream.push(b'\n');
        prop_assert_eq!(decode_stream_commands(&stream), vec![]);
    }

    /// Arbitrary bytes never panic the assembler or the decoders, and a valid line after them is
    /// still decoded (resynchronisation at the next start byte or line end).
    #[test]
    fn arbitrary_bytes_never_panic_and_resync(noise in prop::collection::vec(any::<u8>(), 0..400), seq in any::<u8>(), cmd in arb_command()) {
        let mut asm = LineAssembler::new();
        for &b in &noise {
            if let Assembled::Line(l) = asm.push(b) {
                let _ = decode_command(l);
                let _ = decode_reply(l);
            }
        }
        let _ = decode_command(&noise);
        let _ = decode_reply(&noise);
        let _ = peek_seq(&noise);
        let mut buf = [0u8; MAX_LINE];
        let n = encode_command(seq, &cmd, &mut buf).expect("fits");
        let mut stream = noise.clone();
        stream.extend_from_slice(&buf[..n]);
        let decoded = decode_stream_commands(&stream);
        prop_assert_eq!(decoded.last(), Some(&(seq, cmd)));
    }
}

/// The example lines in docs/protocol.md decode (their CRCs are right).
#[test]
fn the_protocol_doc_examples_decode() {
    let doc = include_str!("../../../../docs/protocol.md");
    let start = doc.find("Examples, host line").expect("examples section");
    let block = &doc[start..];
    let block = &block[block.find("```\n").expect("fence") + 4..];
    let block = &block[..block.find("```").expect("fence end")];
    let mut n = 0;
    for line in block.lines() {
        let b = line.as_bytes();
        let ok = match b.first() {
            Some(b'>') => decode_command(b).is_ok(),
            Some(b'<') => decode_reply(b).is_ok(),
            _ => false,
        };
        assert!(ok, "doc example does not decode: {line}");
        n += 1;
    }
    assert_eq!(n, 6);
}
