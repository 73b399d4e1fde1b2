//! SIGHUP: the current segment's profile re-read and re-planned on a thread of its own, off
//! the tick, and a finished re-read taken in (a valid plan cross-fades in; a bad file is
//! reported and the run goes on unchanged).

use super::Runner;
use format::Level;
use plan::input::InputError;
use plan::run_plan::RunPlan;
use std::time::Duration;
use stepper::clock::Clock;
use stepper::driver::Driver;

/// Why a SIGHUP's re-read of the profile gave no plan (the run goes on unchanged).
#[derive(Debug, thiserror::Error)]
pub enum ReloadError {
    /// The file does not load or plan (located).
    #[error("{0}")]
    Input(InputError),
    /// The re-read's thread ended without an answer.
    #[error("the re-read stopped without an answer")]
    Stopped,
}

impl<C: Clock, D: Driver> Runner<C, D> {
    /// SIGHUP: re-reads and re-plans the current segment's profile on a thread of its own
    /// (planning takes longer than a tick). One at a time: a SIGHUP during a re-read is taken
    /// by it.
    pub(super) fn start_reload(&mut self, deadline: Duration) {
        if self.io.reload.is_some() {
            self.io.event(
                deadline,
                Level::Info,
                "SIGHUP received: a re-read is already under way".into(),
            );
            return;
        }
        let source = self.program.segments()[self.program.index()].source.clone();
        let platform = self.program.plan().platform.clone();
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let spawned = std::thread::Builder::new()
            .name("platformd-reload".into())
            .spawn(move || {
                let plan = source
                    .load()
                    .and_then(|p| RunPlan::new(p, platform))
                    .map_err(ReloadError::Input);
                let _ = tx.send(plan);
            });
        match spawned {
            Ok(_) => {
                self.io.reload = Some(rx);
                self.io.event(
                    deadline,
                    Level::Info,
                    format!(
                        "SIGHUP received: re-reading {}",
                        self.program.segments()[self.program.index()]
                            .source
                            .path()
                            .display()
                    ),
                );
            }
            Err(e) => self.io.event(
                deadline,
                Level::Warning,
                format!("SIGHUP received: cannot start the re-read: {e}"),
            ),
        }
    }

    /// A finished re-read: a valid plan cross-fades in; a bad file is reported and ignored.
    pub(super) fn take_reload(&mut self, deadline: Duration) {
        let Some(rx) = &self.io.reload else { return };
        let result = match rx.try_recv() {
            Ok(r) => r,
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => Err(ReloadError::Stopped),
        };
        self.io.reload = None;
        match result {
            Ok(plan) => {
                let name = plan.profile.name.clone();
                self.program.replace_current(plan);
                self.io.event(
                    deadline,
                    Level::Info,
                    format!("reload: profile {name} planned; cross-fading to it"),
                );
            }
            Err(e) => self.io.event(
                deadline,
                Level::Warning,
                format!("reload refused, the run goes on unchanged: {e}"),
            ),
        }
    }
}
