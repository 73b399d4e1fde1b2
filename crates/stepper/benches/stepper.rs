//! Criterion benchmarks: one planner tick of one axis, and encode plus decode of one tick's
//! frames (the `MV` command and its `P` reply). Results: docs/PERFORMANCE.md, section `stepper`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use stepper::axis::paper_platform;
use stepper::planner::Planner;
use stepper::protocol::{
    Assembled, AxisMove, AxisStatus, Command, Feedback, LineAssembler, MAX_LINE, Reply,
    decode_command, decode_reply, encode_command, encode_reply,
};

fn planner_step(c: &mut Criterion) {
    let level = paper_platform()[0].validate().expect("valid");
    let dt = 0.02;
    let mut planner =
        Planner::new(&level, Duration::from_millis(20), level.neutral_usteps()).expect("planner");
    let mut k = 0u64;
    c.bench_function("planner step (level, 50 Hz, sine target)", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * dt;
            let out = planner.step(black_box(0.2 + 0.002 * t.sin()), black_box(0.002 * t.cos()));
            black_box(out)
        })
    });
}

fn codec(c: &mut Criterion) {
    let cmd = Command::MoveTo([
        AxisMove {
            target_usteps: 161_234,
            rate_usteps_per_s: 12_345,
        },
        AxisMove {
            target_usteps: 29_876,
            rate_usteps_per_s: 4_321,
        },
    ]);
    let reply = Reply::Position(Feedback {
        positions_usteps: [161_111, 29_999],
        status: [AxisStatus(0x03); 2],
    });
    let mut seq = 0u8;
    c.bench_function("encode + decode MV frame", |b| {
        let mut buf = [0u8; MAX_LINE];
        b.iter(|| {
            seq = seq.wrapping_add(1);
            let n = encode_command(seq, black_box(&cmd), &mut buf).expect("fits");
            black_box(decode_command(&buf[..n - 1]).expect("valid"))
        })
    });
    c.bench_function("encode + decode P reply", |b| {
        let mut buf = [0u8; MAX_LINE];
        b.iter(|| {
            seq = seq.wrapping_add(1);
            let n = encode_reply(Some(seq), black_box(&reply), &mut buf).expect("fits");
            black_box(decode_reply(&buf[..n - 1]).expect("valid"))
        })
    });
    c.bench_function("tick exchange: MV + P through the line assembler", |b| {
        let mut buf = [0u8; MAX_LINE];
        let mut asm = LineAssembler::new();
        b.iter(|| {
            seq = seq.wrapping_add(1);
            let n = encode_command(seq, &cmd, &mut buf).expect("fits");
            let mut got = None;
            for &byte in &buf[..n] {
                if let Assembled::Line(l) = asm.push(byte) {
                    got = decode_command(l).ok();
                }
            }
            black_box(got);
            let n = encode_reply(Some(seq), &reply, &mut buf).expect("fits");
            let mut got = None;
            for &byte in &buf[..n] {
                if let Assembled::Line(l) = asm.push(byte) {
                    got = decode_reply(l).ok();
                }
            }
            black_box(got)
        })
    });
}

criterion_group!(benches, planner_step, codec);
criterion_main!(benches);
