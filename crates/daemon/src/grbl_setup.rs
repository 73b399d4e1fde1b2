//! `platformd grbl-setup --config C --controller a`: writes the `$` settings a GRBL board needs
//! for the axes it drives (EEPROM writes happen here only, never at a run's start).

use crate::config::Config;
use crate::outcome::ControllerFailure;
use crate::setup::Setup;
use format::axes::ControllerId;
use plan::input::CommandLineError;
use std::path::Path;
use std::sync::Arc;
use stepper::clock::SystemClock;
use stepper::grbl::GrblDriver;
use stepper::transport::SerialTransport;

/// Writes the settings controller `key` (`a` or `b`) of the config at `config` needs, and
/// returns the lines written (empty: the board was already set up). Bad input is an
/// [`plan::input::InputError`] or [`CommandLineError`] (exit 2); a controller that cannot be
/// reached or set up is a [`ControllerFailure`] (exit 3).
pub fn grbl_setup(config: &Path, key: &str) -> anyhow::Result<Vec<String>> {
    let config = Config::load(config)?;
    let c = ControllerId::from_key(key)
        .ok_or_else(|| CommandLineError::new(format!("--controller {key}: allowed a or b")))?;
    let setup = Setup::new(&config)?;
    let l = &setup.links[c];
    let Some(grbl) = l.driver.grbl() else {
        return Err(CommandLineError::new(format!(
            "--controller {key}: controllers.{key}.driver is \"{}\" in {}, not \"grbl\"",
            l.driver.kind().name(),
            setup.config_path().display()
        ))
        .into());
    };
    let fail = |e: String| ControllerFailure(format!("{c} on {}: {e}", l.port));
    let t = SerialTransport::open(&l.port, l.baud).map_err(|e| fail(e.to_string()))?;
    let mut d = GrblDriver::new(t, grbl.clone(), Arc::new(SystemClock::start()));
    Ok(d.setup(setup.axes.of(c)).map_err(|e| fail(e.to_string()))?)
}
