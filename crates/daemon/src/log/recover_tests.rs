//! `format::recover` on logs this crate's writer made (and cut, as a kill would).

use super::tests::{info, temp_dir};
use super::{Logger, TickRecord};
use format::recover::*;
use std::path::{Path, PathBuf};

/// The partial, the complete file it was cut from, and the offset and length of its last
/// chunk.
fn partial_of_a_killed_run(dir: &Path, ticks: u64) -> (PathBuf, Vec<u8>, (u64, u64)) {
    let logger = Logger::start(dir, info("killed"), 64, true).expect("logger");
    let tx = logger.sender().clone();
    for i in 0..ticks {
        tx.tick(&TickRecord {
            tick: i,
            deadline_ns: i * 20_000_000,
            ..TickRecord::default()
        });
    }
    let partial = logger.partial_path().to_owned();
    drop(tx);
    let done = logger.finish().expect("finish");
    // What a killed run leaves: the complete file without its summary, footer and magic,
    // cut at the end of its last chunk (the data end record and after are dropped).
    let bytes = std::fs::read(&done.path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has one");
    let last = summary.chunk_indexes.last().expect("chunks");
    let end = (last.chunk_start_offset + last.chunk_length + last.message_index_length) as usize;
    std::fs::remove_file(&done.path).expect("rm");
    std::fs::write(&partial, &bytes[..end]).expect("write partial");
    let last = (last.chunk_start_offset, last.chunk_length);
    (partial, bytes, last)
}

// A partial cut after its last chunk recovers every message, metadata record and the
// attachment into a file the indexed reader accepts; a cut inside the last chunk loses that
// chunk only.
#[test]
fn recovers_complete_chunks() {
    let dir = temp_dir("recover");
    std::fs::create_dir_all(&dir).expect("dir");
    let (partial, original, _) = partial_of_a_killed_run(&dir, 200);
    let full = mcap::Summary::read(&original).expect("s").expect("s");
    let total = full.stats.as_ref().map_or(0, |s| s.message_count);
    let r = recover(&partial).expect("recover");
    assert_eq!(r.messages, total);
    assert_eq!((r.metadata, r.attachments, r.dropped_bytes), (3, 1, 0));
    assert!(r.removed_source && !partial.exists() && r.stopped.is_none());
    assert_eq!(r.path.extension().and_then(|e| e.to_str()), Some("mcap"));
    let bytes = std::fs::read(&r.path).expect("read");
    let s = mcap::Summary::read(&bytes).expect("s").expect("indexed");
    let stats = s.stats.expect("stats");
    assert_eq!((stats.message_count, stats.attachment_count), (total, 1));
    assert_eq!(stats.metadata_count, 4, "3 copied + recovered");
    let strict: Vec<_> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .collect::<Result<_, _>>()
        .expect("strict read");
    assert_eq!(strict.len() as u64, total);

    // Cut in the middle of the last chunk: that chunk is dropped, the rest recovers.
    let (partial, _, (offset, len)) = partial_of_a_killed_run(&dir, 200);
    let bytes = std::fs::read(&partial).expect("read");
    let cut = (offset + len / 2) as usize;
    std::fs::write(&partial, &bytes[..cut]).expect("cut");
    let r2 = recover(&partial).expect("recover cut");
    assert!(r2.messages < total && r2.messages > 0, "{r2}");
    assert_eq!(r2.dropped_bytes, cut as u64 - offset, "{r2}");
    assert!(r2.stopped.is_some(), "{r2}");
    assert_ne!(r2.path, r.path, "the first recovered file is not replaced");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn refuses_what_it_must_not_touch() {
    let dir = temp_dir("recover-refuse");
    std::fs::create_dir_all(&dir).expect("dir");
    // A running logger's file is not a leftover.
    let logger = Logger::start(&dir, info("live"), 8, true).expect("logger");
    let live = logger.partial_path().to_owned();
    assert!(matches!(recover(&live), Err(RecoverError::InUse { .. })));
    assert!(recover_leftovers(&dir).is_empty());
    logger.finish().expect("finish");
    // Empty, and not MCAP.
    let empty = dir.join("e.mcap.partial");
    std::fs::write(&empty, b"").expect("w");
    assert!(matches!(recover(&empty), Err(RecoverError::Empty { .. })));
    let junk = dir.join("j.mcap.partial");
    std::fs::write(&junk, b"not an mcap file").expect("w");
    assert!(matches!(recover(&junk), Err(RecoverError::NotMcap { .. })));
    assert!(empty.exists() && junk.exists(), "left alone");
    let left = recover_leftovers(&dir);
    assert_eq!(left.len(), 2);
    assert!(left.iter().all(|(_, r)| r.is_err()));
    let _ = std::fs::remove_dir_all(&dir);
}
