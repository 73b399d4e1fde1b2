//! `platformd synth`: a time series of the wave, the ship, the terminal, the platform's 4 DOF and
//! the axis targets, one row per sample t_n = n / R from t = 0, as CSV or Parquet.
//!
//! The samples are made in blocks of [`BLOCK`] rows: [`compute_block`] synthesises the wave and
//! the six DOF positions of a block (eqs. 15 and 17; by FFT where the grid is uniform, see
//! [`wave::synthesize`]) starting at t = first / R, and maps them sample by sample through the
//! kinematics (positions only). [`write_csv`] formats the block with the shortest decimal that
//! parses back to the same f64 (`zmij`), into reused buffers, on all cores; [`write_parquet`]
//! writes it as one row group of 19 required DOUBLE columns, byte-stream-split and zstd
//! compressed, the columns encoded in parallel. Both writers hold the same values bit for bit.
//!
//! [`run`] is the command: it validates the arguments, plans the profile, and writes to standard
//! output or to `--out`. A regular file is written as `NAME.partial` beside it and renamed when
//! complete, so a failed run leaves nothing that looks complete (and nothing at all); a path that
//! exists and is not a regular file (`/dev/null`, a named pipe) is written in place.

use crate::input::{CommandLineError, InputError};
use crate::run_plan::RunPlan;
use anyhow::Context;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::column::writer::{ColumnCloseResult, ColumnWriterImpl};
use parquet::data_type::DoubleType;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterPropertiesPtr};
use parquet::file::writer::{SerializedFileWriter, SerializedPageWriter, TrackedWrite};
use parquet::schema::types::ColumnDescPtr;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The CSV header, in column order.
pub const HEADER: &str = "t_s,wave_m,surge_m,sway_m,heave_m,roll_rad,pitch_rad,yaw_rad,\
x_l_m,y_l_m,z_l_m,y_s_m,z_s_m,theta_y_rad,theta_z_rad,level_m,lift_m,swing_rad,rotary_rad";

/// Number of columns: t, the wave, 6 DOF, the terminal's 3 translations, the platform's 4 DOF at
/// sea scale, the 4 scaled axis targets.
pub const COLUMN_COUNT: usize = 19;

/// Samples per block: the series are synthesised a block at a time (which bounds memory on long
/// series) starting at t = first / R, and each block is one Parquet row group.
pub const BLOCK: usize = 1 << 20;

/// Rows one CSV formatting task takes at a time (about 8 MiB of text).
const CSV_SLICE: usize = 1 << 15;

/// Capacity of the buffered writer in front of a file or standard output, bytes.
const WRITE_BUFFER_BYTES: usize = 1 << 20;

/// zstd level of the Parquet pages: 1, the fastest; the byte-stream-split encoding before it
/// does most of the work on these smooth series.
const ZSTD_LEVEL: i32 = 1;

/// Output format of `platformd synth`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Format {
    /// Comma-separated text with the header [`HEADER`]; shortest round-trip decimals.
    #[default]
    Csv,
    /// Apache Parquet: one required DOUBLE column per series, named as in [`HEADER`].
    Parquet,
}

/// Number of rows for `duration_s` at `rate_hz`: t = 0, 1/R, ... below the duration.
pub fn sample_count(duration_s: f64, rate_hz: f64) -> usize {
    (duration_s * rate_hz - 1e-9).ceil().max(0.0) as usize
}

/// The column names, in order (the fields of [`HEADER`]).
pub fn column_names() -> impl Iterator<Item = &'static str> {
    HEADER.split(',')
}

/// One block of rows, column-major: `columns[j][m]` is column j (in [`HEADER`] order) of row
/// `first + m`, SI units as the column names say.
#[derive(Debug, Clone, Default)]
pub struct Block {
    /// Index of the block's first sample; its time is first / R.
    pub first: usize,
    /// The 19 columns, each of the block's length.
    pub columns: [Vec<f64>; COLUMN_COUNT],
}

impl Block {
    /// Rows in the block.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// True for a block of no rows.
    pub fn is_empty(&self) -> bool {
        self.columns[0].is_empty()
    }
}

fn workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().clamp(1, 8))
}

/// Fills `block` with samples `first .. first + len` at `rate_hz`: t_n = n / R, the wave and the
/// DOF positions from [`wave::synthesize`] of the block (from t = first / R), and the terminal,
/// platform and target positions from the plan's kinematics, sample by sample, on all cores.
pub fn compute_block(
    plan: &RunPlan,
    rate_hz: f64,
    first: usize,
    len: usize,
    block: &mut Block,
) -> anyhow::Result<()> {
    let synth = wave::synthesize(&plan.components, first as f64 / rate_hz, rate_hz, len);
    block.first = first;
    let (t, rest) = block.columns.split_at_mut(1);
    t[0].clear();
    t[0].extend((first..first + len).map(|n| n as f64 / rate_hz));
    // Columns 1..8: the wave and the six DOFs.
    for (dst, src) in rest.iter_mut().zip(synth.series) {
        *dst = src;
    }
    let (head, mapped) = block.columns.split_at_mut(8);
    let dofs = &head[2..8];
    for c in mapped.iter_mut() {
        // Every row is overwritten below: only a longer block needs new (zeroed) rows.
        c.resize(len, 0.0);
    }
    let chunk = len.div_ceil(workers()).max(1);
    let mut parts: Vec<std::slice::ChunksMut<'_, f64>> =
        mapped.iter_mut().map(|c| c.chunks_mut(chunk)).collect();
    let results: Vec<anyhow::Result<()>> = std::thread::scope(|scope| {
        let mut handles = Vec::new();
        for part in 0.. {
            let out: Vec<&mut [f64]> = parts.iter_mut().filter_map(Iterator::next).collect();
            if out.len() < mapped_len() {
                break;
            }
            let start = part * chunk;
            handles.push(scope.spawn(move || map_rows(plan, dofs, start, out)));
        }
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a kinematics worker panicked")))
            })
            .collect()
    });
    results.into_iter().collect()
}

/// Columns filled by the kinematics: x_l .. rotary.
const fn mapped_len() -> usize {
    COLUMN_COUNT - 8
}

/// Maps rows `start ..` of the DOF columns through the kinematics into `out` (11 columns).
fn map_rows(
    plan: &RunPlan,
    dofs: &[Vec<f64>],
    start: usize,
    mut out: Vec<&mut [f64]>,
) -> anyhow::Result<()> {
    for m in 0..out[0].len() {
        let mut ship = [0.0; wave::DOF_COUNT];
        for (p, d) in ship.iter_mut().zip(dofs) {
            *p = d[start + m];
        }
        // Positions only: synth writes no derivatives, and this is the same values bit for
        // bit as `Plan::tick` at about a quarter of its cost.
        let tick = plan
            .kinematics
            .tick_position(&ship)
            .context("kinematics failed on a synthesised sample")?;
        let (l, p, g) = (tick.pose.terminal, tick.pose.platform, tick.targets);
        let row = [
            l[0],
            l[1],
            l[2],
            p.y_s_m,
            p.z_s_m,
            p.theta_y_rad,
            p.theta_z_rad,
            g.level_m,
            g.lift_m,
            g.swing_rad,
            g.rotary_rad,
        ];
        for (c, v) in out.iter_mut().zip(row) {
            c[m] = v;
        }
    }
    Ok(())
}

/// Calls `f` on each block of `block_rows` rows (the last may be shorter) of the series of
/// `duration_s` at `rate_hz`, in order, reusing one [`Block`].
fn for_each_block(
    plan: &RunPlan,
    duration_s: f64,
    rate_hz: f64,
    block_rows: usize,
    mut f: impl FnMut(&Block) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let n = sample_count(duration_s, rate_hz);
    let block_rows = block_rows.max(1);
    let mut block = Block::default();
    let mut first = 0;
    while first < n {
        let len = block_rows.min(n - first);
        compute_block(plan, rate_hz, first, len, &mut block)?;
        f(&block)?;
        first += len;
    }
    Ok(())
}

/// The text of `v` as the shortest decimal that parses back to the same f64 (Żmij, the
/// successor of Ryū by the same author), without a trailing `.0` on whole numbers (`0`, `12`,
/// `-3`; `1e-7`, `0.25`, `NaN`, `inf` as the formatter writes them).
fn shortest(text: &mut zmij::Buffer, v: f64) -> &[u8] {
    let s = text.format(v);
    s.strip_suffix(".0").unwrap_or(s).as_bytes()
}

/// Copies `src` to `dst[at..]` and returns the end. A number's text is 1-24 bytes: two
/// overlapping fixed-size copies move it without a call to `memmove` per field.
#[inline(always)]
fn put_text(dst: &mut [u8], at: usize, src: &[u8]) -> usize {
    let n = src.len();
    let end = at + n;
    if (16..=32).contains(&n) {
        dst[at..at + 16].copy_from_slice(&src[..16]);
        dst[end - 16..end].copy_from_slice(&src[n - 16..]);
    } else if (8..16).contains(&n) {
        dst[at..at + 8].copy_from_slice(&src[..8]);
        dst[end - 8..end].copy_from_slice(&src[n - 8..]);
    } else if n < 8 {
        for (d, s) in dst[at..end].iter_mut().zip(src) {
            *d = *s;
        }
    } else {
        dst[at..end].copy_from_slice(src);
    }
    end
}

/// For each column, the first column that holds the same values bit for bit over the whole
/// block (itself if none): with the rotation unscaled, theta_y, swing and pitch are one series,
/// as are theta_z, rotary and yaw, so their text is formatted once and copied.
fn duplicate_sources(block: &Block) -> [usize; COLUMN_COUNT] {
    std::array::from_fn(|j| {
        (0..j)
            .find(|&i| {
                let (a, b) = (&block.columns[i], &block.columns[j]);
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            })
            .unwrap_or(j)
    })
}

/// Longest CSV line, bytes: 19 fields of at most 24 characters (the longest shortest
/// round-trip f64, `-1.2345678901234567e-100`, has 24) and their separators.
const LINE_MAX_BYTES: usize = COLUMN_COUNT * 25;

/// Formats rows `range` of `block` as CSV lines into the start of `out` and returns their
/// length in bytes; a column whose `sources` entry names an earlier column copies that
/// column's text. `out` is grown (zeroed) to the longest text the range can take and never
/// shrunk, so a reused buffer is not cleared again; the bytes after the returned length are
/// left over from earlier calls.
fn format_rows(
    block: &Block,
    sources: &[usize; COLUMN_COUNT],
    range: std::ops::Range<usize>,
    out: &mut Vec<u8>,
) -> usize {
    let mut text = zmij::Buffer::new();
    let mut spans = [(0usize, 0usize); COLUMN_COUNT];
    // The slices of the range, so that the row loop indexes within known lengths.
    let columns: [&[f64]; COLUMN_COUNT] = std::array::from_fn(|j| &block.columns[j][range.clone()]);
    let need = range.len() * LINE_MAX_BYTES;
    if out.len() < need {
        out.resize(need, 0);
    }
    let out = &mut out[..need];
    let mut at = 0;
    for m in 0..range.len() {
        for (j, (c, &source)) in columns.iter().zip(sources).enumerate() {
            let start = at;
            at = if source == j {
                put_text(out, at, shortest(&mut text, c[m]))
            } else {
                let (a, b) = spans[source];
                let (done, rest) = out.split_at_mut(at);
                at + put_text(rest, 0, &done[a..b])
            };
            spans[j] = (start, at);
            out[at] = if j + 1 < COLUMN_COUNT { b',' } else { b'\n' };
            at += 1;
        }
    }
    at
}

/// Writes the CSV ([`HEADER`], then one row per sample) to `out` and flushes it, synthesising
/// `block_rows` rows at a time ([`BLOCK`] in the command). Each block is formatted on all
/// cores, `CSV_SLICE` (32768) rows per task into buffers reused over the run, and written in order.
pub fn write_csv(
    plan: &RunPlan,
    duration_s: f64,
    rate_hz: f64,
    block_rows: usize,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    writeln!(out, "{HEADER}")?;
    let mut buffers: Vec<(Vec<u8>, usize)> = vec![(Vec::new(), 0); workers()];
    for_each_block(plan, duration_s, rate_hz, block_rows, |block| {
        let sources = duplicate_sources(block);
        let sources = &sources;
        let mut m = 0;
        while m < block.len() {
            std::thread::scope(|scope| {
                for (i, buf) in buffers.iter_mut().enumerate() {
                    let start = (m + i * CSV_SLICE).min(block.len());
                    let end = (start + CSV_SLICE).min(block.len());
                    scope.spawn(move || {
                        // The buffers' headers sit side by side in `buffers`: formatting into
                        // them in place had both threads write one cache line per field (its
                        // length), which cost as much as the formatting (false sharing). Each
                        // thread works on its own moved-out Vec and puts it back.
                        let mut text = std::mem::take(&mut buf.0);
                        buf.1 = format_rows(block, sources, start..end, &mut text);
                        buf.0 = text;
                    });
                }
            });
            for (buf, len) in &buffers {
                out.write_all(&buf[..*len])?;
            }
            m += CSV_SLICE * buffers.len();
        }
        Ok(())
    })?;
    out.flush()?;
    Ok(())
}

/// The Parquet schema: one required DOUBLE per column of [`HEADER`].
fn parquet_schema() -> anyhow::Result<parquet::schema::types::TypePtr> {
    let fields: String = column_names()
        .map(|c| format!("  required double {c};\n"))
        .collect();
    let message = format!("message platformd_synth {{\n{fields}}}\n");
    Ok(Arc::new(parquet::schema::parser::parse_message_type(
        &message,
    )?))
}

/// Encodes `values` as one column chunk in memory: its bytes and the writer's close result.
fn encode_column(
    descr: ColumnDescPtr,
    props: WriterPropertiesPtr,
    values: &[f64],
) -> parquet::errors::Result<(bytes::Bytes, ColumnCloseResult)> {
    let mut sink = TrackedWrite::new(Vec::new());
    let close = {
        let pages = Box::new(SerializedPageWriter::new(&mut sink));
        let mut w = ColumnWriterImpl::<DoubleType>::new(descr, props, pages);
        w.write_batch(values, None, None)?;
        w.close()?
    };
    Ok((bytes::Bytes::from(sink.into_inner()?), close))
}

/// Writes the series as Parquet to `out`: 19 required DOUBLE columns named as in [`HEADER`],
/// BYTE_STREAM_SPLIT encoding, zstd level 1, one row group per block of `block_rows` rows
/// ([`BLOCK`] in the command), chunk statistics, and key-value metadata `platformd.rate_hz`,
/// `platformd.profile`, `platformd.seed`. The columns of a row group are encoded in parallel,
/// then appended in order. Returns `out`, flushed by the Parquet writer's own buffer only.
pub fn write_parquet<W: Write + Send>(
    plan: &RunPlan,
    duration_s: f64,
    rate_hz: f64,
    block_rows: usize,
    out: W,
) -> anyhow::Result<W> {
    let metadata = vec![
        KeyValue::new("platformd.rate_hz".into(), rate_hz.to_string()),
        KeyValue::new("platformd.profile".into(), plan.profile.name.clone()),
        KeyValue::new("platformd.seed".into(), plan.profile.model.seed.to_string()),
    ];
    let props: WriterPropertiesPtr = Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL)?))
            .set_encoding(Encoding::BYTE_STREAM_SPLIT)
            .set_dictionary_enabled(false)
            .set_statistics_enabled(EnabledStatistics::Chunk)
            .set_max_row_group_size(block_rows.max(1))
            .set_created_by(format!("platformd {}", env!("CARGO_PKG_VERSION")))
            .set_key_value_metadata(Some(metadata))
            .build(),
    );
    let mut writer = SerializedFileWriter::new(out, parquet_schema()?, props.clone())?;
    let descr: Vec<ColumnDescPtr> = (0..COLUMN_COUNT)
        .map(|j| writer.schema_descr().column(j))
        .collect();
    let parts = workers();
    for_each_block(plan, duration_s, rate_hz, block_rows, |block| {
        let mut encoded: Vec<_> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..parts)
                .map(|w| {
                    let (descr, props) = (&descr, &props);
                    scope.spawn(move || {
                        (w..COLUMN_COUNT)
                            .step_by(parts)
                            .map(|j| {
                                encode_column(descr[j].clone(), props.clone(), &block.columns[j])
                                    .map(|e| (j, e))
                            })
                            .collect::<parquet::errors::Result<Vec<_>>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(parquet::errors::ParquetError::General(
                            "a column encoder panicked".into(),
                        ))
                    })
                })
                .collect::<parquet::errors::Result<Vec<Vec<_>>>>()
        })?
        .into_iter()
        .flatten()
        .collect();
        encoded.sort_by_key(|(j, _)| *j);
        let mut group = writer.next_row_group()?;
        for (_, (bytes, close)) in encoded {
            group.append_column(&bytes, close)?;
        }
        group.close()?;
        Ok(())
    })?;
    Ok(writer.into_inner()?)
}

/// Where the series goes. A regular file (or a new one) is written as `NAME.partial` beside the
/// target and renamed onto it by [`commit`](Self::commit); dropped uncommitted, the partial file
/// is removed. Anything else that exists (a device such as `/dev/null`, a named pipe) is written
/// in place: renaming onto it would replace it.
struct Destination {
    target: PathBuf,
    partial: Option<PathBuf>,
}

impl Destination {
    /// Opens `target` for writing; a path that cannot be written is bad input (exit status 2)
    /// and leaves nothing behind.
    fn open(target: &Path) -> Result<(Destination, std::fs::File), InputError> {
        let cannot = |what: &Path, e: std::io::Error| {
            InputError::file(
                target,
                format!("--out cannot be written: {}: {e}", what.display()),
            )
        };
        match std::fs::metadata(target) {
            Ok(m) if m.is_dir() => {
                return Err(InputError::file(
                    target,
                    "--out is a directory: give the path of a file",
                ));
            }
            Ok(m) if !m.is_file() => {
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(target)
                    .map_err(|e| cannot(target, e))?;
                let dest = Destination {
                    target: target.to_path_buf(),
                    partial: None,
                };
                return Ok((dest, file));
            }
            _ => {}
        }
        let Some(name) = target.file_name() else {
            return Err(InputError::file(target, "--out has no file name"));
        };
        let mut partial_name = name.to_os_string();
        partial_name.push(".partial");
        let partial = target.with_file_name(partial_name);
        let file = std::fs::File::create(&partial).map_err(|e| cannot(&partial, e))?;
        let dest = Destination {
            target: target.to_path_buf(),
            partial: Some(partial),
        };
        Ok((dest, file))
    }

    /// Renames the partial file onto the target (nothing to do for a target written in place).
    fn commit(mut self) -> anyhow::Result<()> {
        let Some(partial) = self.partial.take() else {
            return Ok(());
        };
        std::fs::rename(&partial, &self.target).or_else(|e| {
            let _ = std::fs::remove_file(&partial);
            Err(e).with_context(|| format!("cannot write {}", self.target.display()))
        })
    }
}

impl Drop for Destination {
    fn drop(&mut self) {
        if let Some(partial) = self.partial.take() {
            let _ = std::fs::remove_file(partial);
        }
    }
}

/// Checks synth's numeric arguments: `duration_s` >= 0 and `rate_hz` > 0, both finite.
pub fn check_arguments(duration_s: f64, rate_hz: f64) -> Result<(), CommandLineError> {
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(CommandLineError::new(format!(
            "--duration-s must be >= 0 (got {duration_s})"
        )));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(CommandLineError::new(format!(
            "--rate-hz must be > 0 (got {rate_hz})"
        )));
    }
    Ok(())
}

/// Writes the series in `format` to `out`, flushed; returns `out`.
fn write_to<W: Write + Send>(
    plan: &RunPlan,
    duration_s: f64,
    rate_hz: f64,
    format: Format,
    out: W,
) -> anyhow::Result<W> {
    let mut w = std::io::BufWriter::with_capacity(WRITE_BUFFER_BYTES, out);
    match format {
        Format::Csv => write_csv(plan, duration_s, rate_hz, BLOCK, &mut w)?,
        Format::Parquet => {
            w = write_parquet(plan, duration_s, rate_hz, BLOCK, w)?;
            w.flush()?;
        }
    }
    w.into_inner()
        .map_err(|e| anyhow::Error::new(e.into_error()).context("cannot flush the output"))
}

/// `platformd synth`: checks `duration_s` (>= 0) and `rate_hz` (> 0), plans `profile` on the
/// platform of `config` (the built-in paper platform when `None`), and writes the series in
/// `format` to `out` (standard output when `None`). A bad argument is a [`CommandLineError`];
/// a bad profile or config and an `--out` that cannot be written are [`InputError`]s; all exit
/// with status 2 and create no file.
pub fn run(
    profile: &Path,
    config: Option<&Path>,
    duration_s: f64,
    rate_hz: f64,
    out: Option<&Path>,
    format: Format,
) -> anyhow::Result<()> {
    check_arguments(duration_s, rate_hz)?;
    let plan = RunPlan::load(profile, config)?;
    match out {
        None => {
            write_to(&plan, duration_s, rate_hz, format, std::io::stdout())?;
        }
        Some(path) => {
            let (dest, file) = Destination::open(path)?;
            write_to(&plan, duration_s, rate_hz, format, file)
                .with_context(|| format!("cannot write {}", path.display()))?;
            dest.commit()?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn put_text_copies_every_length_exactly() {
        let src: Vec<u8> = (1..=40).collect();
        for n in 0..=40 {
            let mut dst = [0u8; 64];
            let end = put_text(&mut dst, 3, &src[..n]);
            assert_eq!(end, 3 + n);
            assert_eq!(&dst[3..end], &src[..n], "length {n}");
            assert!(
                dst[..3].iter().chain(&dst[end..]).all(|&b| b == 0),
                "length {n}"
            );
        }
    }

    /// The row text against a plain join of each value's formatting, with duplicated columns,
    /// whole numbers, the longest texts and non-finite values, in a reused buffer that holds
    /// longer text from an earlier call.
    #[test]
    fn format_rows_writes_what_a_plain_join_writes() {
        let values = [
            0.0,
            -0.0,
            12.0,
            -3.0,
            0.25,
            1e-7,
            -1.2345678901234567e-100,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.1 + 0.2,
        ];
        let rows = 40;
        let mut block = Block::default();
        for (j, c) in block.columns.iter_mut().enumerate() {
            *c = (0..rows)
                .map(|m| values[(m * 7 + j * 3) % values.len()])
                .collect();
        }
        block.columns[14] = block.columns[6].clone();
        block.columns[18] = block.columns[14].clone();
        let sources = duplicate_sources(&block);
        assert_eq!((sources[14], sources[18]), (6, 6));
        let mut out = vec![b'x'; 100_000];
        for range in [0..rows, 5..9, 7..7] {
            let len = format_rows(&block, &sources, range.clone(), &mut out);
            let mut text = zmij::Buffer::new();
            let want: String = range
                .map(|m| {
                    let fields: Vec<String> = block
                        .columns
                        .iter()
                        .map(|c| String::from_utf8_lossy(shortest(&mut text, c[m])).into_owned())
                        .collect();
                    fields.join(",") + "\n"
                })
                .collect();
            assert_eq!(String::from_utf8_lossy(&out[..len]), want);
        }
    }
}
