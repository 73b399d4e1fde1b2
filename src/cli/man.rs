//! `platformd man`: the manual page, roff (section 1), generated from the parser.

use super::print_stdout;
use std::process::ExitCode;

/// Runs it.
pub fn run() -> anyhow::Result<ExitCode> {
    print_stdout(&man_page()?)?;
    Ok(ExitCode::SUCCESS)
}

/// The manual page, roff (clap_mangen): the command and its options, then each subcommand
/// with its own options, the exit statuses and the files of the package.
fn man_page() -> std::io::Result<String> {
    let cmd = crate::command();
    let mut out = Vec::new();
    let man = clap_mangen::Man::new(cmd.clone()).section("1");
    man.render_title(&mut out)?;
    man.render_name_section(&mut out)?;
    man.render_synopsis_section(&mut out)?;
    man.render_description_section(&mut out)?;
    man.render_options_section(&mut out)?;
    let mut text = String::from(".SH COMMANDS\n");
    for sub in cmd.get_subcommands().filter(|c| !c.is_hide_set()) {
        let about = sub.get_about().map(ToString::to_string).unwrap_or_default();
        text.push_str(&format!(
            ".SS \"platformd {}\"\n{}\n",
            sub.get_name(),
            roff_escape(&about)
        ));
        for arg in sub.get_arguments().filter(|a| !a.is_hide_set()) {
            let value = arg
                .get_value_names()
                .map(|v| v.iter().map(ToString::to_string).collect::<Vec<_>>())
                .unwrap_or_else(|| vec![arg.get_id().as_str().to_uppercase()])
                .join(" ");
            let takes = arg.get_action().takes_values();
            let flag = match arg.get_long() {
                Some(l) if takes => format!("\\fB\\-\\-{}\\fR \\fI{}\\fR", roff_escape(l), value),
                Some(l) => format!("\\fB\\-\\-{}\\fR", roff_escape(l)),
                None => format!("\\fI{value}\\fR"),
            };
            let help = arg.get_help().map(ToString::to_string).unwrap_or_default();
            text.push_str(&format!(".TP\n{flag}\n{}\n", roff_escape(&help)));
        }
    }
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(EXIT_STATUS_ROFF.as_bytes());
    man.render_version_section(&mut out)?;
    String::from_utf8(out).map_err(std::io::Error::other)
}

/// The man page's EXIT STATUS and FILES sections (docs/daemon.md has the same table).
const EXIT_STATUS_ROFF: &str = r#".SH "EXIT STATUS"
.TP
\fB0\fR
done: parked at neutral, axes stopped, log complete (or an offline command succeeded)
.TP
\fB1\fR
an unexpected error (the message says what)
.TP
\fB2\fR
bad input: profile, config or command line; nothing started, no log
.TP
\fB3\fR
controller fault: axes emergency-stopped, log complete with the fault event
.TP
\fB4\fR
log fault: the motion was ramped out and parked first
.TP
\fB5\fR
stopped at once by a second signal (not parked)
.SH FILES
.TP
\fI/etc/platformd/\fR
profiles and the platform config the systemd unit runs (storm.toml, platform.toml)
.TP
\fI/var/lib/platformd/\fR
the MCAP logs of the service (StateDirectory)
.TP
\fI/usr/share/doc/platformd/\fR
README.md, docs/ and the example configs
"#;

/// `text` with roff's special characters escaped (backslash, a leading dot or quote).
fn roff_escape(text: &str) -> String {
    let t = text.replace('\\', "\\e").replace('-', "\\-");
    match t.chars().next() {
        Some('.' | '\'') => format!("\\&{t}"),
        _ => t,
    }
}
