//! The motion-sensor input: a thread that reads the sensor's serial port or UDP socket, decodes
//! the stream ([`super::StreamDecoder`]), stamps each record's arrival on the run's injected
//! clock, maps it through the mount and hands the caller [`format::MeasuredMsg`]s through a
//! bounded queue that drops (and counts) rather than waits. The tick drains it without waiting
//! ([`SensorInput::drain`]).
//!
//! # Silence
//!
//! When no valid record has arrived for `silent_ms` (from the start, or from the last one), the
//! input queues one [`SensorEvent::Silent`] at the moment the bound passed, on the run's clock;
//! the next valid record ends the silence. Whether a silence is a warning or a fault is the
//! caller's (`[sensor] silent_is_fault`). Bad records do not end a silence.

use super::config::{SensorConfig, SensorEndpoint};
use super::mount::Mapper;
use super::stream::{Decoded, StreamDecoder};
use super::{BAD_RECORDS_KEPT, BadRecord, SensorSample};
use crate::terminal::TimeBase;
use format::Axes;
use format::{MeasuredMsg, SensorFormat};
use std::fmt;
use std::io::{self, Read};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;
use stepper::clock::SharedClock;

/// Capacity of the input-to-caller queue, events (ten seconds at 200 Hz).
pub const QUEUE_EVENTS: usize = 2048;

/// What the input hands the caller.
// Samples are nearly every event: boxing them would allocate once more per sample for the rare
// small variants' sake.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum SensorEvent {
    /// A decoded sample for `/platform/measured`.
    Sample(MeasuredMsg),
    /// One of the first [`BAD_RECORDS_KEPT`] bad records, with its bytes (log it as a warning;
    /// later ones are only counted in [`SensorStats::bad_records`]).
    Bad {
        /// When it arrived, Unix ns.
        arrival_unix_ns: u64,
        /// The record.
        record: BadRecord,
    },
    /// No valid record for longer than the bound.
    Silent {
        /// The last valid record's arrival (or the input's start), Unix ns.
        since_unix_ns: u64,
        /// When the bound passed, Unix ns.
        at_unix_ns: u64,
    },
}

/// The input cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SensorError {
    /// The UDP address cannot be bound.
    #[error("cannot listen for the motion sensor on UDP {addr}: {error}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        error: io::Error,
    },
    /// The serial port cannot be opened.
    #[error("cannot open the motion sensor's serial port {port}: {error}")]
    Serial {
        /// The device.
        port: String,
        /// Why.
        error: serialport::Error,
    },
    /// The virtual sensor's pseudo-terminal or socket cannot be made.
    #[error("cannot set up the virtual sensor's output: {0}")]
    Output(String),
    /// A thread cannot be started.
    #[error("cannot start the motion sensor's thread: {0}")]
    Thread(io::Error),
}

/// What the input did so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorStats {
    /// Bytes read.
    pub bytes: u64,
    /// Samples decoded (each queued, or dropped if the queue was full).
    pub records: u64,
    /// Records that did not decode.
    pub bad_records: u64,
    /// Valid records that carry no sample.
    pub other_records: u64,
    /// Silences past the bound.
    pub silences: u64,
    /// Events dropped because the queue was full.
    pub dropped: u64,
}

#[derive(Default)]
struct Counters {
    bytes: AtomicU64,
    records: AtomicU64,
    bad_records: AtomicU64,
    other_records: AtomicU64,
    silences: AtomicU64,
    dropped: AtomicU64,
    /// The last valid record's arrival, Unix ns (0: none yet).
    last_arrival: AtomicU64,
}

enum Source {
    Udp(UdpSocket),
    Serial(Box<dyn serialport::SerialPort>),
}

/// The running input: the caller's end of its queue.
pub struct SensorInput {
    rx: Receiver<SensorEvent>,
    counters: Arc<Counters>,
    first_bad: Arc<Mutex<Vec<BadRecord>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    local_addr: Option<SocketAddr>,
}

impl fmt::Debug for SensorInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SensorInput")
            .field("local_addr", &self.local_addr)
            .field("stats", &self.stats())
            .finish()
    }
}

fn open(
    config: &SensorConfig,
    poll: Duration,
) -> Result<(Source, Option<SocketAddr>), SensorError> {
    Ok(match &config.input {
        SensorEndpoint::Udp(addr) => {
            let bind = |error| SensorError::Bind { addr: *addr, error };
            let s = UdpSocket::bind(addr).map_err(bind)?;
            s.set_read_timeout(Some(poll)).map_err(bind)?;
            let local = s.local_addr().ok();
            (Source::Udp(s), local)
        }
        SensorEndpoint::Serial { port, baud } => {
            let p = serialport::new(port, *baud)
                .timeout(poll)
                .open()
                .map_err(|error| SensorError::Serial {
                    port: port.clone(),
                    error,
                })?;
            (Source::Serial(p), None)
        }
    })
}

impl SensorInput {
    /// Opens the input of `config` and starts its thread. Arrivals are stamped on `clock`,
    /// whose zero is Unix time `start_unix_ns` (the run's start: the log's timeline).
    pub fn start(
        config: &SensorConfig,
        clock: SharedClock,
        start_unix_ns: u64,
    ) -> Result<SensorInput, SensorError> {
        // Wake often enough to see a silence within a tenth of its bound.
        let poll = Duration::from_secs_f64((config.silent_ms / 1e4).clamp(0.002, 0.05));
        let (source, local_addr) = open(config, poll)?;
        let (tx, rx) = mpsc::sync_channel(QUEUE_EVENTS);
        let counters = Arc::new(Counters::default());
        let first_bad = Arc::new(Mutex::new(Vec::with_capacity(BAD_RECORDS_KEPT)));
        let stop = Arc::new(AtomicBool::new(false));
        let time = TimeBase::Run {
            clock,
            start_unix_ns,
        };
        let mut r = Reading {
            tx,
            counters: counters.clone(),
            first_bad: first_bad.clone(),
            decoder: match config.input {
                SensorEndpoint::Udp(_) => StreamDecoder::for_datagrams(config.format),
                SensorEndpoint::Serial { .. } => StreamDecoder::new(config.format),
            },
            mapper: Mapper::new(config.mount),
            format: config.format,
            latency_s: config.latency_ms / 1e3,
            silence_ns: (config.silent_ms * 1e6).round() as u64,
            last_valid: time.now_unix_ns(),
            silent: false,
            start_unix_ns,
            time,
        };
        let stop_flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("sensor".into())
            .spawn(move || r.run(source, &stop_flag))
            .map_err(SensorError::Thread)?;
        Ok(SensorInput {
            rx,
            counters,
            first_bad,
            stop,
            thread: Some(thread),
            local_addr,
        })
    }

    /// The UDP address it listens on (the port chosen when the config said `:0`).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.local_addr
    }

    /// Every event waiting, without waiting for more: call it in the tick and take them all.
    pub fn drain(&self) -> impl Iterator<Item = SensorEvent> + '_ {
        self.rx.try_iter()
    }

    /// The next event, waiting at most `timeout` (for tests and tools, not the tick).
    pub fn next_timeout(&self, timeout: Duration) -> Option<SensorEvent> {
        self.rx.recv_timeout(timeout).ok()
    }

    /// The counters so far.
    pub fn stats(&self) -> SensorStats {
        let g = |a: &AtomicU64| a.load(Ordering::SeqCst);
        let c = &self.counters;
        SensorStats {
            bytes: g(&c.bytes),
            records: g(&c.records),
            bad_records: g(&c.bad_records),
            other_records: g(&c.other_records),
            silences: g(&c.silences),
            dropped: g(&c.dropped),
        }
    }

    /// Samples decoded so far (each already queued when counted).
    pub fn records(&self) -> u64 {
        self.counters.records.load(Ordering::SeqCst)
    }

    /// The first [`BAD_RECORDS_KEPT`] bad records, with their bytes.
    pub fn first_bad(&self) -> Vec<BadRecord> {
        self.first_bad
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The last valid record's arrival, Unix ns on the run's timeline.
    pub fn last_arrival_unix_ns(&self) -> Option<u64> {
        Some(self.counters.last_arrival.load(Ordering::SeqCst)).filter(|t| *t != 0)
    }

    /// Stops the thread (within its poll, at most 50 ms) and returns the counters.
    pub fn stop(mut self) -> SensorStats {
        self.shutdown();
        self.stats()
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for SensorInput {
    fn drop(&mut self) {
        self.shutdown();
    }
}

struct Reading {
    tx: SyncSender<SensorEvent>,
    counters: Arc<Counters>,
    first_bad: Arc<Mutex<Vec<BadRecord>>>,
    decoder: StreamDecoder,
    mapper: Mapper,
    format: SensorFormat,
    latency_s: f64,
    silence_ns: u64,
    /// The last valid record's arrival (or the start), Unix ns.
    last_valid: u64,
    silent: bool,
    start_unix_ns: u64,
    time: TimeBase,
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
    )
}

impl Reading {
    fn send(&self, e: SensorEvent) {
        if self.tx.try_send(e).is_err() {
            self.counters.dropped.fetch_add(1, Ordering::SeqCst);
        }
    }

    fn run(&mut self, mut source: Source, stop: &AtomicBool) {
        let mut buf = vec![0u8; 65_536];
        while !stop.load(Ordering::SeqCst) {
            match &mut source {
                Source::Udp(s) => match s.recv(&mut buf) {
                    Ok(n) => self.bytes(&buf[..n], true),
                    Err(e) if is_timeout(&e) => {}
                    // A transient error (ICMP port unreachable reported on a UDP socket): go on.
                    Err(_) => std::thread::sleep(Duration::from_millis(5)),
                },
                Source::Serial(p) => match p.read(&mut buf) {
                    Ok(0) => {}
                    Ok(n) => self.bytes(&buf[..n], false),
                    Err(e) if is_timeout(&e) => {}
                    // A pty whose other side has gone, a USB adapter unplugged: wait, retry.
                    Err(_) => std::thread::sleep(Duration::from_millis(20)),
                },
            }
            self.check_silence();
        }
    }

    fn bytes(&mut self, data: &[u8], datagram: bool) {
        let at = self.time.now_unix_ns();
        self.counters
            .bytes
            .fetch_add(data.len() as u64, Ordering::SeqCst);
        let mut decoder = self.decoder.clone();
        let mut handle = |d: Decoded| self.decoded(d, at);
        decoder.push(data, &mut handle);
        if datagram {
            decoder.end_datagram(&mut handle);
        }
        self.decoder = decoder;
    }

    fn decoded(&mut self, d: Decoded, at: u64) {
        match d {
            Decoded::Sample(s) => {
                self.last_valid = at;
                self.silent = false;
                let msg = self.message(&s, at);
                self.send(SensorEvent::Sample(msg));
                self.counters.last_arrival.store(at, Ordering::SeqCst);
                // Counted after it is queued: a waiter that sees the count finds the sample.
                self.counters.records.fetch_add(1, Ordering::SeqCst);
            }
            Decoded::Bad(record) => {
                let n = self.counters.bad_records.fetch_add(1, Ordering::SeqCst);
                if n < BAD_RECORDS_KEPT as u64 {
                    self.first_bad
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .push(record);
                    self.send(SensorEvent::Bad {
                        arrival_unix_ns: at,
                        record,
                    });
                }
            }
            Decoded::Other => {
                self.counters.other_records.fetch_add(1, Ordering::SeqCst);
            }
        }
    }

    fn message(&mut self, s: &SensorSample, at: u64) -> MeasuredMsg {
        let arrival_t_s = at.saturating_sub(self.start_unix_ns) as f64 / 1e9;
        MeasuredMsg {
            arrival_unix_ns: at,
            arrival_t_s,
            observed_t_s: arrival_t_s - self.latency_s,
            sensor_time_s: s.sensor_time_s,
            format: self.format,
            status: s.status.to_log(),
            quantities: s.quantities,
            axes: Axes(self.mapper.map(&s.quantities)),
        }
    }

    fn check_silence(&mut self) {
        if self.silent {
            return;
        }
        if self.time.now_unix_ns().saturating_sub(self.last_valid) > self.silence_ns {
            self.silent = true;
            self.counters.silences.fetch_add(1, Ordering::SeqCst);
            self.send(SensorEvent::Silent {
                since_unix_ns: self.last_valid,
                at_unix_ns: self.last_valid.saturating_add(self.silence_ns),
            });
        }
    }
}
