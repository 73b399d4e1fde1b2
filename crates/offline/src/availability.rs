//! Link availability per campaign segment, from the terminal's `/terminal/link` records:
//! time-weighted shares of up, down and unknown, the outages and their durations, and the
//! received power and bit error ratio the terminal reported.
//!
//! # Definitions
//!
//! - The link's state at time t is the state of the latest record at or before t (records
//!   are taken in time order; equal times keep their order). Before the first record it is
//!   unknown. With a silence bound, a state other than unknown holds at most that long after
//!   its record, then it is unknown (so a log that lacks the receiver's own unknown records
//!   still never counts a silence as up).
//! - Shares are time-weighted over the segment `[start_s, end_s)`: `up_pct + down_pct +
//!   unknown_pct = 100`. `up_pct_of_known` is up / (up + down), the availability with the
//!   unknown time left out; it is shown beside, never instead.
//! - An outage is a maximal interval in which the state is down (down then unknown then down is
//!   two outages). An outage that crosses a segment boundary counts in each segment it touches,
//!   with the part inside it.
//! - Percentiles are nearest-rank: the p-th of n sorted values is the value at rank
//!   ceil(p n / 100) (1-based).
//! - RSSI and BER statistics are over the records in the segment that carry them (not
//!   time-weighted).

use format::LinkState;

/// One `/terminal/link` record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkRecord {
    /// Arrival time on the log's timeline, s.
    pub t_s: f64,
    /// The state.
    pub state: LinkState,
    /// Received power, dBm, if reported.
    pub rssi_dbm: Option<f64>,
    /// Bit error ratio, if reported.
    pub ber: Option<f64>,
}

/// A segment of the campaign: its label and its time span on the log's timeline, s.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSpan {
    /// Its label.
    pub label: String,
    /// Start, s.
    pub start_s: f64,
    /// End, s (> start).
    pub end_s: f64,
}

/// Nearest-rank percentiles of a set of durations, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

/// Statistics of a reported value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValueStats {
    /// Records carrying it.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// Largest.
    pub max: f64,
}

/// The availability of one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Availability {
    /// The segment's label.
    pub label: String,
    /// Its length, s.
    pub duration_s: f64,
    /// Time up, s.
    pub up_s: f64,
    /// Time down, s.
    pub down_s: f64,
    /// Time unknown, s.
    pub unknown_s: f64,
    /// Time up, % of the segment.
    pub up_pct: f64,
    /// Time down, % of the segment.
    pub down_pct: f64,
    /// Time unknown, % of the segment.
    pub unknown_pct: f64,
    /// up / (up + down), %, when any state was known.
    pub up_pct_of_known: Option<f64>,
    /// Outages in the segment.
    pub outages: usize,
    /// Their durations inside the segment, when there were any.
    pub outage_durations_s: Option<Percentiles>,
    /// Received power, dBm.
    pub rssi_dbm: Option<ValueStats>,
    /// Bit error ratio.
    pub ber: Option<ValueStats>,
}

/// Input that cannot be judged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AvailabilityError {
    /// A record's time is not finite.
    #[error("record {index} has a time that is not a finite number")]
    RecordTime {
        /// Its index.
        index: usize,
    },
    /// A segment's span is empty or not finite.
    #[error("segment `{label}` spans {start_s} .. {end_s} s: give finite times with end > start")]
    Span {
        /// Its label.
        label: String,
        /// Its start, s.
        start_s: f64,
        /// Its end, s.
        end_s: f64,
    },
    /// The silence bound is not a positive number.
    #[error("the silence bound {0} s is not > 0")]
    Silence(f64),
}

/// A piece of the state timeline: `[from, to)` in `state`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    from: f64,
    to: f64,
    state: LinkState,
}

/// The state timeline from the records, merged into maximal pieces, from -inf to +inf.
fn timeline(records: &[LinkRecord], silence_s: Option<f64>) -> Vec<Piece> {
    let mut out: Vec<Piece> = Vec::new();
    let mut push = |from: f64, to: f64, state: LinkState| {
        if to <= from {
            return;
        }
        match out.last_mut() {
            Some(p) if p.state == state && p.to == from => p.to = to,
            _ => out.push(Piece { from, to, state }),
        }
    };
    let first = records.first().map_or(f64::INFINITY, |r| r.t_s);
    push(f64::NEG_INFINITY, first, LinkState::Unknown);
    for (i, r) in records.iter().enumerate() {
        let next = records.get(i + 1).map_or(f64::INFINITY, |n| n.t_s);
        let held_until = match (r.state, silence_s) {
            (LinkState::Unknown, _) | (_, None) => next,
            (_, Some(s)) => next.min(r.t_s + s),
        };
        push(r.t_s, held_until, r.state);
        push(held_until, next, LinkState::Unknown);
    }
    out
}

/// Nearest-rank percentile `p` (0 < p <= 100) of sorted `xs` (not empty).
fn rank(xs: &[f64], p: f64) -> f64 {
    let n = xs.len();
    let r = ((p / 100.0) * n as f64).ceil() as usize;
    xs[r.clamp(1, n) - 1]
}

fn percentiles(mut xs: Vec<f64>) -> Option<Percentiles> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    Some(Percentiles {
        p50: rank(&xs, 50.0),
        p90: rank(&xs, 90.0),
        p99: rank(&xs, 99.0),
        max: xs[xs.len() - 1],
    })
}

fn value_stats(mut xs: Vec<f64>) -> Option<ValueStats> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    Some(ValueStats {
        count: xs.len(),
        mean: xs.iter().sum::<f64>() / xs.len() as f64,
        min: xs[0],
        p50: rank(&xs, 50.0),
        max: xs[xs.len() - 1],
    })
}

/// The availability of each segment (definitions in the module doc). `records` need not be
/// sorted; `silence_s`, when given, bounds how long a state holds without a new record.
pub fn availability(
    records: &[LinkRecord],
    segments: &[SegmentSpan],
    silence_s: Option<f64>,
) -> Result<Vec<Availability>, AvailabilityError> {
    if let Some(s) = silence_s
        && !(s.is_finite() && s > 0.0)
    {
        return Err(AvailabilityError::Silence(s));
    }
    if let Some(index) = records.iter().position(|r| !r.t_s.is_finite()) {
        return Err(AvailabilityError::RecordTime { index });
    }
    let mut sorted = records.to_vec();
    sorted.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let pieces = timeline(&sorted, silence_s);
    let mut out = Vec::with_capacity(segments.len());
    for seg in segments {
        let (a, b) = (seg.start_s, seg.end_s);
        if !(a.is_finite() && b.is_finite() && b > a) {
            return Err(AvailabilityError::Span {
                label: seg.label.clone(),
                start_s: a,
                end_s: b,
            });
        }
        let (mut up, mut down, mut unknown) = (0.0, 0.0, 0.0);
        let mut outages = Vec::new();
        for p in &pieces {
            let d = p.to.min(b) - p.from.max(a);
            if d <= 0.0 {
                continue;
            }
            match p.state {
                LinkState::Up => up += d,
                LinkState::Down => {
                    down += d;
                    outages.push(d);
                }
                LinkState::Unknown => unknown += d,
            }
        }
        let in_seg = sorted.iter().filter(|r| r.t_s >= a && r.t_s < b);
        let rssi: Vec<f64> = in_seg.clone().filter_map(|r| r.rssi_dbm).collect();
        let ber: Vec<f64> = in_seg.filter_map(|r| r.ber).collect();
        let duration_s = b - a;
        let pct = |x: f64| 100.0 * x / duration_s;
        out.push(Availability {
            label: seg.label.clone(),
            duration_s,
            up_s: up,
            down_s: down,
            unknown_s: unknown,
            up_pct: pct(up),
            down_pct: pct(down),
            unknown_pct: pct(unknown),
            up_pct_of_known: (up + down > 0.0).then(|| 100.0 * up / (up + down)),
            outages: outages.len(),
            outage_durations_s: percentiles(outages),
            rssi_dbm: value_stats(rssi),
            ber: value_stats(ber),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use LinkState::{Down, Unknown, Up};

    fn rec(t_s: f64, state: LinkState) -> LinkRecord {
        LinkRecord {
            t_s,
            state,
            rssi_dbm: None,
            ber: None,
        }
    }

    fn span(label: &str, start_s: f64, end_s: f64) -> SegmentSpan {
        SegmentSpan {
            label: label.into(),
            start_s,
            end_s,
        }
    }

    // A synthetic log with known outages, worked by hand:
    //
    // segment A [0, 100): unknown 0-2, up 2-10, down 10-13, up 13-40, down 40-41, up 41-90
    //   (a second "up" at 70 keeps it within the 30 s silence bound), down 90-100 (the outage
    //   goes on into B): up 84, down 14, unknown 2; outages 3, 1, 10.
    // segment B [100, 200): down 100-105, up 105-135, then silence (no record for 30 s, the
    //   bound) unknown 135-160, up 160-190, down 190-200: up 60, down 15, unknown 25;
    //   outages 5, 10.
    #[test]
    fn known_outages_give_exact_numbers() {
        let mut records = vec![
            rec(0.0, Unknown),
            rec(2.0, Up),
            rec(10.0, Down),
            rec(13.0, Up),
            rec(40.0, Down),
            rec(41.0, Up),
            rec(70.0, Up),
            rec(90.0, Down),
            rec(105.0, Up),
            rec(160.0, Up),
            rec(190.0, Down),
        ];
        // RSSI and BER on some records of A only.
        records[1].rssi_dbm = Some(-30.0);
        records[3].rssi_dbm = Some(-34.0);
        records[5].rssi_dbm = Some(-32.0);
        records[3].ber = Some(1e-9);
        // Out of order on purpose: they are sorted by time.
        records.swap(2, 8);
        let segs = [span("A", 0.0, 100.0), span("B", 100.0, 200.0)];
        let r = availability(&records, &segs, Some(30.0)).expect("valid");
        let a = &r[0];
        assert_eq!((a.up_s, a.down_s, a.unknown_s), (84.0, 14.0, 2.0));
        assert_eq!((a.up_pct, a.down_pct, a.unknown_pct), (84.0, 14.0, 2.0));
        assert_eq!(a.up_pct_of_known, Some(100.0 * 84.0 / 98.0));
        assert_eq!(a.outages, 3);
        assert_eq!(
            a.outage_durations_s,
            Some(Percentiles {
                p50: 3.0,
                p90: 10.0,
                p99: 10.0,
                max: 10.0
            })
        );
        assert_eq!(
            a.rssi_dbm,
            Some(ValueStats {
                count: 3,
                mean: -32.0,
                min: -34.0,
                p50: -32.0,
                max: -30.0
            })
        );
        assert_eq!(a.ber.map(|b| (b.count, b.max)), Some((1, 1e-9)));
        let b = &r[1];
        assert_eq!((b.up_s, b.down_s, b.unknown_s), (60.0, 15.0, 25.0));
        assert_eq!(b.outages, 2);
        assert_eq!(
            b.outage_durations_s,
            Some(Percentiles {
                p50: 5.0,
                p90: 10.0,
                p99: 10.0,
                max: 10.0
            })
        );
        assert_eq!((b.rssi_dbm, b.ber), (None, None));
        // Without the silence bound B's up holds through the silence: up 85, unknown 0.
        let r = availability(&records, &segs, None).expect("valid");
        assert_eq!((r[1].up_s, r[1].unknown_s), (85.0, 0.0));
    }

    // Percentile ranks: of 1..=10, p50 is 5, p90 is 9, p99 is 10; of one value, all are it.
    #[test]
    fn nearest_rank() {
        let xs: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(
            (rank(&xs, 50.0), rank(&xs, 90.0), rank(&xs, 99.0)),
            (5.0, 9.0, 10.0)
        );
        assert_eq!(rank(&[7.0], 50.0), 7.0);
    }

    #[test]
    fn edge_cases() {
        // No records: all unknown, no outage.
        let r = availability(&[], &[span("s", 0.0, 10.0)], None).expect("valid");
        assert_eq!(
            (r[0].unknown_pct, r[0].outages, r[0].up_pct_of_known),
            (100.0, 0, None)
        );
        // Down then unknown then down is two outages; unknown is never up.
        let recs = [
            rec(0.0, Down),
            rec(1.0, Unknown),
            rec(2.0, Down),
            rec(3.0, Up),
        ];
        let r = availability(&recs, &[span("s", 0.0, 4.0)], None).expect("valid");
        assert_eq!((r[0].outages, r[0].up_s, r[0].unknown_s), (2, 1.0, 1.0));
        assert!(availability(&[], &[span("s", 1.0, 1.0)], None).is_err());
        assert!(availability(&[rec(f64::NAN, Up)], &[], None).is_err());
        assert!(availability(&[], &[], Some(0.0)).is_err());
    }
}
