//! The platformd daemon: profile to motion on the platform on a fixed-rate tick.
