//! `platformd figures` (issue 6; being written).

/// Runs `platformd figures`.
pub fn run(_args: &super::FiguresArgs) -> anyhow::Result<()> {
    anyhow::bail!("platformd figures is not built yet")
}
