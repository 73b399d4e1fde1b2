//! `platformd report` (issue 6; being written).

/// Runs `platformd report`.
pub fn run(_args: &super::ReportArgs) -> anyhow::Result<()> {
    anyhow::bail!("platformd report is not built yet")
}
