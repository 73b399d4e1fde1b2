//! Settings at connect and in `platformd grbl-setup`: `$$` read, compared and written.

use super::{
    ExpectedSetting, GrblDriver, GrblSettings, SETUP_ROUNDS, SettingMismatch, compare_settings,
};
use crate::axis::Axis;
use crate::driver::DriverError;
use crate::transport::Transport;

impl<T: Transport> GrblDriver<T> {
    /// Reads the `$$` dump.
    pub fn read_settings(&mut self) -> Result<GrblSettings, DriverError> {
        let mut seen = GrblSettings::new();
        self.command("$$", Some(&mut seen))?;
        Ok(seen)
    }

    /// Resets the board and compares its `$$` with what `axes` need: the mismatches, each
    /// with its fix line (empty when all is well). Writes nothing.
    pub fn check_settings(
        &mut self,
        axes: [&Axis; 2],
    ) -> Result<Vec<SettingMismatch>, DriverError> {
        let (_, expected) = self.link_for(axes)?;
        self.reset_and_identify()?;
        self.settings_mismatches(&expected)
    }

    /// Reads `$$` and compares it with `expected`. A dump that differs is read once more and
    /// that second reading is the answer: the line has no checksum, so one garbled setting
    /// line must not be taken for the board's (a board set wrong says so twice).
    pub(super) fn settings_mismatches(
        &mut self,
        expected: &[ExpectedSetting],
    ) -> Result<Vec<SettingMismatch>, DriverError> {
        let seen = self.read_settings()?;
        if compare_settings(&seen, expected).is_empty() {
            return Ok(Vec::new());
        }
        let seen = self.read_settings()?;
        Ok(compare_settings(&seen, expected))
    }

    /// `platformd grbl-setup`: resets the board, writes the settings `axes` need where they
    /// differ, and reads them back; returns the lines written. A line GRBL refused, or a value
    /// that reads back different, is written again in the next of [`SETUP_ROUNDS`] rounds (a
    /// setting line garbled on the way is refused, `error:1`, or stores a wrong value; writing
    /// the right value again is harmless). Refuses if they still differ after the last round,
    /// with what differs and what GRBL said.
    pub fn setup(&mut self, axes: [&Axis; 2]) -> Result<Vec<String>, DriverError> {
        let (_, expected) = self.link_for(axes)?;
        self.reset_and_identify()?;
        let mut left = self.settings_mismatches(&expected)?;
        let mut written: Vec<String> = Vec::new();
        let mut refusals: Vec<String> = Vec::new();
        for _ in 0..SETUP_ROUNDS {
            if left.is_empty() {
                break;
            }
            refusals.clear();
            for line in left.iter().map(SettingMismatch::fix_line) {
                match self.command(&line, None) {
                    Ok(()) => {
                        if !written.contains(&line) {
                            written.push(line);
                        }
                    }
                    Err(DriverError::Controller(why)) => {
                        tracing::warn!("{why}; written again in the next round");
                        refusals.push(why);
                    }
                    Err(e) => return Err(e),
                }
            }
            left = self.settings_mismatches(&expected)?;
        }
        if left.is_empty() {
            return Ok(written);
        }
        Err(DriverError::Refused(format!(
            "GRBL settings still differ after writing them {SETUP_ROUNDS} times: {}{}",
            left.iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join("; "),
            if refusals.is_empty() {
                String::new()
            } else {
                format!(" ({})", refusals.join("; "))
            }
        )))
    }
}
