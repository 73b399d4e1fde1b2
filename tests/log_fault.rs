//! A real full disk (issue 10.2): the daemon logs into a 2 MiB tmpfs until the disk is full.
//! The run must ramp out and park (the motion is safe, only the record is at risk), stop and
//! disable the axes, exit 4, say so on stderr, and leave nothing that reads as a good log: no
//! `.mcap`, only a `.partial` cut back to its last whole record.

use crate::util::{files_ending, platformd_bin, read_log, temp_dir, workspace_root};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A tmpfs mounted for the life of the guard, unmounted on drop.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(at).map_err(|e| e.to_string())?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_owned());
        }
        Ok(Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_log_disk_ramps_out_parks_disables_and_exits_4() {
    let dir = temp_dir("log_fault_disk_full");
    let mnt = dir.join("mnt");
    let disk = match Tmpfs::mount(&mnt, "2m") {
        Ok(d) => d,
        Err(e) => {
            // Needs root (or CAP_SYS_ADMIN); the CI and the dev machine run as root.
            println!("skipped: mount -t tmpfs -o size=2m is not permitted here: {e}");
            return;
        }
    };
    // 600 s of storm on simulated time logs far more than 2 MiB: the disk fills mid-motion.
    let out = Command::new(platformd_bin())
        .arg("--profile")
        .arg(workspace_root().join("configs/storm.toml"))
        .args(["--simulate", "--fast", "--duration-s", "600", "--log-dir"])
        .arg(&disk.0)
        .output()
        .expect("platformd runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{stdout}\n{stderr}");
    // Stated on stderr (where journald picks it up) as it happens, and in the summary.
    assert!(
        stderr.contains("platformd: log fault: cannot write the log")
            && stderr.contains("No space left on device")
            && stderr.contains("ramping out and parking"),
        "{stderr}"
    );
    assert!(
        stdout.contains("run ended: log fault:")
            && stdout.contains("the motion was ramped out and parked (A confirmed, B confirmed)"),
        "{stdout}"
    );
    // It stopped long before the 600 s: the fault, not the duration, ended the run.
    let sea: f64 = stdout
        .split("sea time ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("sea time in the summary");
    assert!(sea < 600.0, "{stdout}");
    // Nothing that reads as a complete log; the .partial ends on a record boundary and holds
    // the motion up to the fault, within the limits.
    assert!(files_ending(&disk.0, ".mcap").is_empty());
    let partial = files_ending(&disk.0, ".mcap.partial");
    assert_eq!(partial.len(), 1, "{partial:?}");
    let log = read_log(&partial[0], true);
    assert!(log.topic(format::Topic::PlatformCommand).count() > 100);
    // The fault table's row (docs/daemon.md): how much sea time the disk held, and what was
    // lost after the failure (the ramp-out and the park, which went on without a record).
    let last_s = log
        .topic(format::Topic::PlatformTarget)
        .last()
        .map_or(0.0, |m| m.log_time_ns as f64 * 1e-9);
    let first_s = log
        .topic(format::Topic::PlatformTarget)
        .next()
        .map_or(0.0, |m| m.log_time_ns as f64 * 1e-9);
    let lost = stdout
        .split(" log records lost")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .unwrap_or("?");
    println!(
        "| log disk full (2 MiB tmpfs) | the tick after the logger's failed write: {:.1} s of the run on disk, then {lost} records lost (ramp-out and park), run ended at sea time {sea:.2} s | ramped out, parked at neutral, stopped and disabled: A confirmed, B confirmed | {} |",
        last_s - first_s,
        out.status.code().unwrap_or(-1)
    );
    drop(disk);
    assert!(
        !mnt.join(partial[0].file_name().expect("name")).exists(),
        "unmounted"
    );
}
