//! systemd notification (`Type=notify`): READY=1 when motion starts, STATUS= updates,
//! STOPPING=1, and WATCHDOG=1 from the tick loop itself, so a stuck loop trips the watchdog.
//! Without `NOTIFY_SOCKET` (a plain process) every call does nothing.
//!
//! READY, STATUS and STOPPING go through `sd-notify`. The watchdog ping is sent on a datagram
//! socket connected once at start: `sd_notify::notify` reads the environment and opens a socket
//! on every call, which would allocate in the tick.

use std::os::unix::net::UnixDatagram;
use std::time::Duration;

/// The service's link to systemd.
#[derive(Debug)]
pub struct Notifier {
    watchdog: Option<(UnixDatagram, Duration)>,
}

impl Notifier {
    /// Reads `NOTIFY_SOCKET` and `WATCHDOG_USEC` once.
    pub fn from_env() -> Notifier {
        let watchdog = sd_notify::watchdog_enabled().and_then(|interval| {
            let path = std::env::var_os("NOTIFY_SOCKET")?;
            let sock = UnixDatagram::unbound().ok()?;
            // Never block the tick on a slow reader: a ping that does not fit is dropped.
            sock.set_nonblocking(true).ok()?;
            let bytes = std::os::unix::ffi::OsStrExt::as_bytes(path.as_os_str());
            let connected = if let Some(name) = bytes.strip_prefix(b"@") {
                use std::os::linux::net::SocketAddrExt;
                std::os::unix::net::SocketAddr::from_abstract_name(name)
                    .and_then(|a| sock.connect_addr(&a))
            } else {
                sock.connect(&path)
            };
            connected.ok().map(|()| (sock, interval))
        });
        Notifier { watchdog }
    }

    /// How often the tick loop must ping, if the watchdog is on: half the interval systemd set.
    pub fn watchdog_period(&self) -> Option<Duration> {
        self.watchdog.as_ref().map(|(_, d)| *d / 2)
    }

    /// READY=1 with a status line.
    pub fn ready(&self, status: &str) {
        let _ = sd_notify::notify(&[
            sd_notify::NotifyState::Ready,
            sd_notify::NotifyState::Status(status),
        ]);
    }

    /// STATUS=...
    pub fn status(&self, status: &str) {
        let _ = sd_notify::notify(&[sd_notify::NotifyState::Status(status)]);
    }

    /// STOPPING=1 with a status line.
    pub fn stopping(&self, status: &str) {
        let _ = sd_notify::notify(&[
            sd_notify::NotifyState::Stopping,
            sd_notify::NotifyState::Status(status),
        ]);
    }

    /// WATCHDOG=1, allocation-free.
    pub fn watchdog(&self) {
        if let Some((sock, _)) = &self.watchdog {
            let _ = sock.send(b"WATCHDOG=1");
        }
    }
}
