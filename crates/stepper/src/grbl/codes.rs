//! GRBL 1.1's numbered alarms (`ALARM:N`) and errors (`error:N`), with their meanings in this
//! project's words (after GRBL's `doc/csv/alarm_codes_en_US.csv` and `error_codes_en_US.csv`).

/// What `ALARM:code` means; `None` for a code GRBL 1.1 does not define.
pub fn alarm_meaning(code: u16) -> Option<&'static str> {
    Some(match code {
        1 => "hard limit: a limit switch tripped during motion; position is lost, re-home",
        2 => {
            "soft limit: a motion target lies outside the machine travel ($130-$132); \
              position is kept"
        }
        3 => "reset while in motion: steps may have been lost, position is uncertain",
        4 => "probe fail: the probe was not in its expected state before the probing cycle",
        5 => "probe fail: the probe did not touch within the programmed travel",
        6 => "homing fail: the homing cycle was reset",
        7 => "homing fail: the safety door opened during homing",
        8 => "homing fail: pulling off did not release the limit switch",
        9 => "homing fail: no limit switch found within the search distance",
        10 => "homing fail: a second switch of a dual-motor axis was not found",
        _ => return None,
    })
}

/// `error:8`: a `$` command (a `$J=` jog among them) reached GRBL outside Idle and Jog.
pub const IDLE_ERROR: u16 = 8;

/// `error:15`: a jog target lies outside the machine travel (soft limits, `$130`-`$132`).
pub const TRAVEL_EXCEEDED: u16 = 15;

/// What `error:code` means; `None` for a code GRBL 1.1 does not define.
pub fn error_meaning(code: u16) -> Option<&'static str> {
    Some(match code {
        1 => "a G-code word has no letter",
        2 => "a number is missing or malformed",
        3 => "unknown or unsupported `$` command",
        4 => "a negative value where a positive one is required",
        5 => "homing is not enabled in the settings ($22)",
        6 => "the step pulse time must be at least 3 us ($0)",
        7 => "the EEPROM could not be read: settings were reset to their defaults",
        8 => "this `$` command needs GRBL to be idle",
        9 => "G-code is locked out in the alarm or jog state",
        10 => "soft limits need homing to be enabled ($20 needs $22=1)",
        11 => "line too long: it was dropped unexecuted",
        12 => "a `$` setting would exceed the highest step rate",
        13 => "the safety door is open",
        14 => "a build-info or start-up line is too long for the EEPROM",
        15 => "jog target outside the machine travel: the jog was ignored",
        16 => "a jog command without `=` or with a forbidden G-code",
        17 => "laser mode needs a PWM output",
        20 => "unsupported or invalid G-code command",
        21 => "two G-code commands of one modal group in a block",
        22 => "no feed rate set",
        23 => "a G-code command that needs an integer value got another",
        24 => "two G-code commands in a block both need the axis words",
        25 => "a G-code word repeated in a block",
        26 => "a G-code command needs axis words and got none",
        27 => "line number outside 1 .. 9999999",
        28 => "a G-code command lacks its P or L word",
        29 => "unsupported work coordinate system (G54-G59 only)",
        30 => "G53 needs G0 or G1 as the active motion mode",
        31 => "axis words left unused while G80 is active",
        32 => "an arc without axis words in its plane",
        33 => "an invalid motion target (impossible arc or probe target)",
        34 => "an arc by radius cannot be computed",
        35 => "an arc by offset lacks its offset word",
        36 => "G-code words left unused in a block",
        37 => "tool length offset on an axis other than the configured one",
        38 => "tool number above the supported maximum",
        _ => return None,
    })
}

/// `ALARM:3 (reset while in motion: ...)`: the code named with its meaning.
pub fn describe_alarm(code: u16) -> String {
    format!(
        "GRBL ALARM:{code} ({})",
        alarm_meaning(code).unwrap_or("an alarm GRBL 1.1 does not define")
    )
}

/// `error:22 (no feed rate set)`: the code named with its meaning.
pub fn describe_error(code: u16) -> String {
    format!(
        "GRBL error:{code} ({})",
        error_meaning(code).unwrap_or("an error GRBL 1.1 does not define")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_documented_code_has_a_meaning() {
        for c in 1..=10 {
            assert!(alarm_meaning(c).is_some(), "ALARM:{c}");
        }
        for c in (1..=17).chain(20..=38) {
            assert!(error_meaning(c).is_some(), "error:{c}");
        }
        assert_eq!(alarm_meaning(0), None);
        assert_eq!(error_meaning(18), None);
        assert!(describe_alarm(3).starts_with("GRBL ALARM:3 (reset while in motion"));
        assert!(describe_error(99).contains("does not define"));
    }
}
