//! The virtual controller behind an in-memory line ([`InMemoryController`]): the same model
//! that answers on a pty, executed in the host's thread.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::{
    Clock, Fault, FaultState, Model, Shared, Snapshot, VirtualConfig, VirtualError, err, lock,
};
use crate::protocol::{
    Assembled, Identity, LineAssembler, MAX_LINE, PROTOCOL_VERSION, decode_command, encode_reply,
    peek_seq,
};

/// A virtual controller behind an in-memory line: the host's [`crate::transport::Transport`]
/// and the controller in one value. Each line the host sends is executed and answered in the
/// caller's thread at once, on the controller's clock; nothing waits, no thread or
/// pseudo-terminal exists, so a run on a [`ManualClock`] is exact and repeatable (the runner's
/// unit tests use it). The line has no timing, as an unpaced pseudo-terminal; an empty read on
/// the real clock waits out its timeout, on a simulated clock it returns at once (the host then
/// moves the clock to its reply deadline, see [`Clock::peer_wait`]).
///
/// Faults are injected through [`InMemoryHandle::inject`] as on [`VirtualController`], except
/// [`Fault::DelayReplies`]: a line without timing cannot hold a reply for a while (use a
/// [`VirtualController`] with [`LineTiming`] for that).
///
/// [`ManualClock`]: super::ManualClock
/// [`VirtualController`]: super::VirtualController
/// [`LineTiming`]: super::LineTiming
pub struct InMemoryController {
    /// The controller's name (for Debug).
    id: Identity,
    clock: Arc<dyn Clock>,
    asm: LineAssembler,
    /// Reply bytes the host has not read yet.
    out: std::collections::VecDeque<u8>,
    shared: Arc<Shared>,
}

/// Injects faults into, and reads the state of, an [`InMemoryController`] that the host owns.
#[derive(Clone)]
pub struct InMemoryHandle {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for InMemoryController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InMemoryController")
            .field("name", &self.id)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for InMemoryHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InMemoryHandle").finish_non_exhaustive()
    }
}

impl InMemoryController {
    /// A controller with `config` (its clock included) and the handle that injects its faults.
    pub fn new(config: VirtualConfig) -> Result<(Self, InMemoryHandle), VirtualError> {
        let id = Identity::new(PROTOCOL_VERSION, 2, &config.name)
            .ok_or_else(|| VirtualError::BadName(config.name.clone()))?;
        let model = Model::new(&config, id);
        let shared = Arc::new(Shared {
            snapshot: Mutex::new(model.snapshot()),
            model: Mutex::new(model),
            faults: Mutex::new(FaultState::default()),
            stop: AtomicBool::new(false),
        });
        let handle = InMemoryHandle {
            shared: Arc::clone(&shared),
        };
        Ok((
            Self {
                id,
                clock: config.clock,
                asm: LineAssembler::new(),
                out: std::collections::VecDeque::new(),
                shared,
            },
            handle,
        ))
    }

    /// Handles one complete line as the serving thread of [`VirtualController`] does.
    ///
    /// [`VirtualController`]: super::VirtualController
    fn handle_line(&mut self, line: &[u8]) {
        let mut model = lock(&self.shared.model);
        let mut f = lock(&self.shared.faults);
        if f.stalled {
            model.stats.ignored_while_stalled += 1;
            return;
        }
        if f.dead_switches {
            for a in &mut model.axes {
                a.dead_min = true;
            }
        }
        let (seq, reply) = match decode_command(line) {
            Ok((seq, cmd)) => {
                model.update(self.clock.now());
                (Some(seq), model.execute(cmd))
            }
            Err(e) => {
                model.stats.bad_lines += 1;
                (peek_seq(line), err(e.wire_code(), 0))
            }
        };
        let mut out = [0u8; MAX_LINE];
        let Ok(len) = encode_reply(seq, &reply, &mut out) else {
            return;
        };
        if f.drop > 0 {
            f.drop -= 1;
            model.stats.dropped += 1;
            return;
        }
        if f.corrupt > 0 {
            f.corrupt -= 1;
            // As the serving thread does: a printable byte with bit 0 flipped stays printable.
            out[len / 2] ^= 0x01;
            model.stats.corrupted += 1;
        }
        self.out.extend(&out[..len]);
        model.stats.replies += 1;
    }

    fn publish(&self) {
        let model = lock(&self.shared.model);
        *lock(&self.shared.snapshot) = model.snapshot();
    }

    fn hung_up(&self) -> bool {
        lock(&self.shared.faults).hang_up
    }
}

impl crate::transport::Transport for InMemoryController {
    fn send(&mut self, bytes: &[u8]) -> Result<(), crate::transport::TransportError> {
        if self.hung_up() {
            return Err(crate::transport::TransportError::Disconnected {
                detail: "in-memory line hung up".into(),
            });
        }
        for &b in bytes {
            match self.asm.push(b) {
                Assembled::Pending => {}
                Assembled::Dropped(_) => lock(&self.shared.model).stats.bad_lines += 1,
                Assembled::Line(line) => {
                    let mut copy = [0u8; MAX_LINE];
                    let n = line.len().min(MAX_LINE);
                    copy[..n].copy_from_slice(&line[..n]);
                    self.handle_line(&copy[..n]);
                }
            }
        }
        self.publish();
        Ok(())
    }

    fn recv(
        &mut self,
        buf: &mut [u8],
        timeout: Duration,
    ) -> Result<usize, crate::transport::TransportError> {
        if self.hung_up() {
            return Err(crate::transport::TransportError::Disconnected {
                detail: "in-memory line hung up".into(),
            });
        }
        if self.out.is_empty() {
            // The model moves on while the host waits, as the serving thread's polls do.
            lock(&self.shared.model).update(self.clock.now());
            self.publish();
            if !self.clock.is_simulated() {
                std::thread::sleep(timeout);
            }
            return Err(crate::transport::TransportError::TimedOut);
        }
        let n = buf.len().min(self.out.len());
        for (slot, b) in buf.iter_mut().zip(self.out.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

impl InMemoryHandle {
    /// Injects a fault; false (nothing injected) for [`Fault::DelayReplies`], which a line
    /// without timing cannot express.
    pub fn inject(&self, fault: Fault) -> bool {
        let mut f = lock(&self.shared.faults);
        match fault {
            Fault::DropReplies(n) => f.drop += n,
            Fault::CorruptReplies(n) => f.corrupt += n,
            Fault::DelayReplies { .. } => return false,
            Fault::Stall => f.stalled = true,
            Fault::Resume => f.stalled = false,
            Fault::HangUp => f.hang_up = true,
            Fault::DeadSwitches => f.dead_switches = true,
        }
        true
    }

    /// The state after the last line the controller handled (or the last empty read).
    pub fn snapshot(&self) -> Snapshot {
        *lock(&self.shared.snapshot)
    }

    /// The true plate position of both axes at the clock's time now, microsteps (physical,
    /// slot order), as [`super::VirtualController::plate_now`].
    pub fn plate_now(&self) -> [f64; 2] {
        lock(&self.shared.model).plate_now()
    }
}
