//! The report section (in progress).
