//! `platformd sweep` (issue 6; being written).

/// Runs `platformd sweep`.
pub fn run(_args: &super::SweepArgs) -> anyhow::Result<()> {
    anyhow::bail!("platformd sweep is not built yet")
}
