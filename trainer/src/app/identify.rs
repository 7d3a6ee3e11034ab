//! `identify`: a step-test record in, fitted models and a loop file out.

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::{atomically, write_file};
use crate::plot::palette;
use crate::plot::{FitCurve, IdentifyFigure, identify_figure};
use serde::Serialize;
use sim::identify::{Fit, Record, Structure, identify as fit_all};
use std::path::Path;

/// Largest record `identify` reads.
pub const MAX_RECORD_BYTES: u64 = 64 << 20;

/// Most rows a record may have: every fit simulates the whole record at
/// each step of its search, and 10⁵ rows take about a minute for the four
/// structures (10⁶ took 223 s, silently). The record's step is the loop
/// file's sample time, so identify does not thin it itself.
pub const MAX_ROWS: usize = 100_000;

/// Which column of a record holds a signal: by its header's name or by
/// its 1-based number (`--t Time`, `--u 2`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Column {
    /// The header's name (matched exactly, else ignoring case).
    Name(String),
    /// The column's number, from 1.
    Number(usize),
}

impl std::str::FromStr for Column {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let s = s.trim();
        if s.is_empty() {
            return Err("a column is a header name or a number from 1".into());
        }
        match s.parse::<usize>() {
            Ok(0) => Err("columns are numbered from 1".into()),
            Ok(n) => Ok(Self::Number(n)),
            Err(_) => Ok(Self::Name(s.to_string())),
        }
    }
}

impl std::fmt::Display for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Name(name) => write!(f, "'{name}'"),
            Self::Number(n) => write!(f, "number {n}"),
        }
    }
}

/// The columns of `t`, `u` and `y`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Columns {
    /// Time (s).
    pub t: Column,
    /// Input.
    pub u: Column,
    /// Output.
    pub y: Column,
}

impl Default for Columns {
    /// The headers `t`, `u`, `y`.
    fn default() -> Self {
        Self {
            t: Column::Name("t".into()),
            u: Column::Name("u".into()),
            y: Column::Name("y".into()),
        }
    }
}

/// Jitter in the time stamps, as a fraction of the record's step, below
/// which rows count as evenly spaced (as written: rounding).
const EVEN: f64 = 1e-3;

/// Jitter, as a fraction of the step, up to which a record is resampled
/// onto the even grid; beyond it (a gap, or an irregular log) it is
/// refused.
pub const MAX_JITTER: f64 = 0.1;

/// What reading a record did to it, besides reading it.
#[derive(Serialize, Clone, Debug, Default, PartialEq)]
pub struct Reading {
    /// The field separator found in the header: `,`, `;` or a tab.
    pub separator: String,
    /// Whether numbers were written with a decimal comma (`;`-separated).
    pub decimal_comma: bool,
    /// The header names of the `t`, `u`, `y` columns read.
    pub columns: [String; 3],
    /// Data rows in the file.
    pub rows: usize,
    /// Lines of rows that repeated the time stamp of the row before them:
    /// each was kept in place of the one before (the value in force from
    /// then on).
    pub repeated_time_kept_later: Vec<usize>,
    /// When the time stamps jittered: the rows resampled onto the even grid.
    pub resampled: Option<Resampling>,
}

/// A jittered record resampled onto its even grid: `y` interpolated
/// linearly, `u` held from the last row at or before each grid time.
#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Resampling {
    /// Rows whose time stamp was off the grid.
    pub rows_moved: usize,
    /// The largest distance of a row from its grid time (s).
    pub largest_shift_s: f64,
}

/// A record as read: absolute `t`, `u`, `y` per row, evenly spaced.
#[derive(Clone, Debug, PartialEq)]
pub struct RawRecord {
    /// Time (s) per row.
    pub t: Vec<f64>,
    /// Input per row.
    pub u: Vec<f64>,
    /// Output per row.
    pub y: Vec<f64>,
    /// Decimal places of the finest-written `t` (`None` when a time is
    /// written with an exponent): the record's time resolution.
    pub t_decimals: Option<usize>,
    /// The step between rows (s), at the record's time resolution.
    pub step: f64,
    /// What reading did.
    pub reading: Reading,
}

/// Decimal places of a number as written (`"0.100000000"`: 9); `None` for
/// one written with an exponent.
fn decimals(text: &str) -> Option<usize> {
    if text.contains(['e', 'E']) {
        return None;
    }
    Some(text.split_once('.').map_or(0, |(_, f)| f.len()))
}

/// `value` rounded to `decimals` places, through its decimal text (the f64
/// nearest the rounded value), when that is a rounding of it.
fn at_resolution(value: f64, decimals: Option<usize>) -> f64 {
    match decimals {
        Some(d) if d <= 15 => format!("{value:.d$}").parse().unwrap_or(value),
        _ => value,
    }
}

impl RawRecord {
    /// The record's sample time: its step between rows at the resolution
    /// the time stamps are written in (`t` to 9 decimals in steps of 0.1
    /// gives 0.1, not 0.09999999999999999).
    pub fn sample_time(&self) -> f64 {
        self.step
    }
}

/// Reads a record: a header, then rows with (at least) the columns of
/// `t`, `u` and `y`, checking every value (docs/LOOP.md, "From a step
/// test").
///
/// # Errors
/// [`Error::Invalid`] naming the row and what is wrong, [`Error::Io`].
pub fn read_record(path: &Path, columns: &Columns) -> Result<RawRecord> {
    let bytes = crate::fs::read_capped(path, MAX_RECORD_BYTES, "a record")?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::invalid(format!("{} is not UTF-8 text", path.display())))?;
    parse_record_with(&text, path, columns)
}

/// [`parse_record_with`] for the columns `t`, `u`, `y`.
///
/// # Errors
/// As [`parse_record_with`].
pub fn parse_record(text: &str, path: &Path) -> Result<RawRecord> {
    parse_record_with(text, path, &Columns::default())
}

/// [`read_record`] on a file's text; `path` names it in errors.
///
/// Accepted as a data logger writes it: a byte-order mark, CRLF line
/// ends, `,`, `;` or tab separators (the header's), a decimal comma with
/// `;`, other columns (ignored), a repeated time stamp (the later row is
/// kept: the value in force from then on), time stamps that jitter by up
/// to [`MAX_JITTER`] of the step (resampled onto the even grid). Refused in
/// one line naming the row and the fix: rows out of time order, a gap, more
/// jitter, a value that is not a finite number, too few rows.
///
/// # Errors
/// [`Error::Invalid`] naming the row and what is wrong.
pub fn parse_record_with(text: &str, path: &Path, columns: &Columns) -> Result<RawRecord> {
    let bad =
        |line: usize, why: String| Error::invalid(format!("{} line {line}: {why}", path.display()));
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let header_line = text.lines().next().unwrap_or("");
    let separator = [b',', b';', b'\t']
        .into_iter()
        .max_by_key(|&c| header_line.bytes().filter(|&b| b == c).count())
        .filter(|&c| header_line.as_bytes().contains(&c))
        .unwrap_or(b',');
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(separator)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let names: Vec<&str> = headers.iter().collect();
    let column = |which: &Column, flag: &str| -> Result<usize> {
        let found = match which {
            Column::Number(n) => (*n <= names.len()).then(|| n - 1),
            Column::Name(name) => names
                .iter()
                .position(|h| h == name)
                .or_else(|| names.iter().position(|h| h.eq_ignore_ascii_case(name))),
        };
        found.ok_or_else(|| {
            bad(
                1,
                format!(
                    "no column {which} (the header has {}): name one with {flag} NAME or {flag} NUMBER",
                    names.join(", ")
                ),
            )
        })
    };
    let (ct, cu, cy) = (
        column(&columns.t, "--t")?,
        column(&columns.u, "--u")?,
        column(&columns.y, "--y")?,
    );
    let mut rows: Vec<(usize, [f64; 3])> = Vec::new();
    let mut t_decimals = Some(0);
    let mut decimal_comma = false;
    let mut reading = Reading {
        separator: match separator {
            b'\t' => "tab".into(),
            c => char::from(c).to_string(),
        },
        columns: [ct, cu, cy].map(|c| names[c].to_string()),
        ..Reading::default()
    };
    let (mut counted_byte, mut counted_line) = (0, 1);
    for (i, row) in reader.records().enumerate() {
        let row = row.map_err(|e| bad(i + 2, e.to_string()))?;
        // Lines counted from the text itself (the reader's own count
        // misses the lines of a CRLF file).
        let line = match row.position() {
            Some(p) => {
                // In a CRLF file the reader's position is the line's
                // `\n`, in an LF file its first byte: count through it.
                let byte = (p.byte() as usize + 1).min(text.len());
                counted_line += text.as_bytes()[counted_byte..byte]
                    .iter()
                    .filter(|&&b| b == b'\n')
                    .count();
                counted_byte = byte;
                counted_line
            }
            None => i + 2,
        };
        if row.iter().all(str::is_empty) {
            continue;
        }
        reading.rows += 1;
        let mut value = |c: usize, name: &str| -> Result<f64> {
            let text = row.get(c).unwrap_or("");
            // A decimal comma: only where `,` does not separate fields.
            let number = if separator != b',' && text.contains(',') && !text.contains('.') {
                decimal_comma = true;
                std::borrow::Cow::Owned(text.replace(',', "."))
            } else {
                std::borrow::Cow::Borrowed(text)
            };
            match number.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(
                    line,
                    format!("{name} = '{text}' is not a finite number"),
                )),
            }
        };
        let values = [value(ct, "t")?, value(cu, "u")?, value(cy, "y")?];
        t_decimals = t_decimals
            .zip(decimals(&row.get(ct).unwrap_or("").replace(',', ".")))
            .map(|(a, b)| a.max(b));
        if let Some(&(_, [previous, ..])) = rows.last() {
            if values[0] < previous {
                return Err(bad(
                    line,
                    format!(
                        "t = {} comes before the row above it (t = {previous}): the record is \
                         not in time order; sort it by t",
                        values[0]
                    ),
                ));
            }
            if values[0] == previous {
                // The later row holds the value in force from then on.
                rows.pop();
                reading.repeated_time_kept_later.push(line);
            }
        }
        rows.push((line, values));
    }
    reading.decimal_comma = decimal_comma;
    let n = rows.len();
    if n < sim::identify::MIN_SAMPLES {
        return Err(Error::invalid(format!(
            "{}: {n} rows are too few to fit a model: give at least {}",
            path.display(),
            sim::identify::MIN_SAMPLES
        )));
    }
    if n > MAX_ROWS {
        return Err(Error::invalid(format!(
            "{}: {n} rows, more than the {MAX_ROWS} identify fits (about a minute): \
             log the step at the loop's own sample time, or keep one row in {}",
            path.display(),
            n.div_ceil(MAX_ROWS)
        )));
    }
    let mut steps: Vec<f64> = rows.windows(2).map(|p| p[1].1[0] - p[0].1[0]).collect();
    steps.sort_by(f64::total_cmp);
    let step = at_resolution(steps[steps.len() / 2], t_decimals);
    let mut jittered = false;
    for pair in rows.windows(2) {
        let (line, d) = (pair[1].0, pair[1].1[0] - pair[0].1[0]);
        let off = (d - step).abs() / step;
        if off <= EVEN {
            continue;
        }
        if off <= MAX_JITTER {
            jittered = true;
            continue;
        }
        return Err(bad(
            line,
            if d >= 1.5 * step {
                format!(
                    "t jumps by {d} s where the record steps by {step} s: a gap of about {:.0} \
                     missing samples; cut the record there or fill the gap",
                    d / step - 1.0
                )
            } else {
                format!(
                    "t steps by {d} s where the record steps by {step} s: more than the {:.0} % \
                     jitter that is resampled; resample the record evenly",
                    100.0 * MAX_JITTER
                )
            },
        ));
    }
    let t0 = rows[0].1[0];
    let column_of = |k: usize| rows.iter().map(|r| r.1[k]).collect::<Vec<f64>>();
    let (t, u, y) = if jittered {
        let (t, u, y, resampling) = resample(&column_of(0), &column_of(1), &column_of(2), step);
        reading.resampled = Some(resampling);
        (t, u, y)
    } else {
        (
            (0..n).map(|k| t0 + k as f64 * step).collect(),
            column_of(1),
            column_of(2),
        )
    };
    if t.len() < sim::identify::MIN_SAMPLES {
        return Err(Error::invalid(format!(
            "{}: {} samples are too few to fit a model: give at least {}",
            path.display(),
            t.len(),
            sim::identify::MIN_SAMPLES
        )));
    }
    Ok(RawRecord {
        t,
        u,
        y,
        t_decimals,
        step,
        reading,
    })
}

/// `t`, `u`, `y` on the even grid `t₀ + k·step` up to the last row: `y`
/// interpolated linearly between the rows around each grid time, `u` the
/// last row's at or before it (what a zero-order hold put out then).
fn resample(
    t: &[f64],
    u: &[f64],
    y: &[f64],
    step: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Resampling) {
    let t0 = t[0];
    let count = ((t[t.len() - 1] - t0) / step + EVEN).floor() as usize + 1;
    let (mut gt, mut gu, mut gy) = (Vec::new(), Vec::new(), Vec::new());
    let mut i = 0;
    for k in 0..count {
        let at = t0 + k as f64 * step;
        while i + 1 < t.len() && t[i + 1] <= at {
            i += 1;
        }
        let next = (i + 1).min(t.len() - 1);
        let value = if next == i || t[next] == t[i] {
            y[i]
        } else {
            let w = ((at - t[i]) / (t[next] - t[i])).clamp(0.0, 1.0);
            y[i] + w * (y[next] - y[i])
        };
        gt.push(at);
        gu.push(u[i]);
        gy.push(value);
    }
    let (mut moved, mut largest) = (0, 0.0f64);
    for &ti in t {
        let shift = ((ti - t0) / step).round().mul_add(-step, ti - t0).abs();
        if shift > EVEN * step {
            moved += 1;
            largest = largest.max(shift);
        }
    }
    (
        gt,
        gu,
        gy,
        Resampling {
            rows_moved: moved,
            largest_shift_s: largest,
        },
    )
}

/// The settings of an identification.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IdentifyRequest {
    /// The record's columns of `t`, `u`, `y`.
    pub columns: Columns,
    /// The input before the record; `None`: 0 when the input never changes
    /// in the record (its step was at the first row, from rest at 0), `u`
    /// of the first row when the record starts steady (`u₀ = u₁`), else 0
    /// (a record that starts with its step, as `simulate --record` writes).
    pub u_rest: Option<f64>,
    /// `[loop] setpoint` of the written loop; `None`: a tenth of the
    /// output's range in the record, in the direction the output moved.
    pub setpoint: Option<f64>,
    /// `[loop] u_limits`, in deviation from `u_rest`; `None`: the range
    /// the input covered in the record, its rest included.
    pub u_limits: Option<[f64; 2]>,
    /// `[loop] samples`; `None`: left out, so that it is derived.
    pub samples: Option<u32>,
    /// The longest episode the loop may have (a device's buffer): a
    /// derived `T` beyond it is written as this.
    pub max_samples: Option<u32>,
    /// The model to write; `None`: the least AIC among the fits whose
    /// every parameter the record identifies.
    pub model: Option<Structure>,
    /// Write `[plant]` alone, without the model set: gains tuned on it
    /// then meet the constraint on that one model only.
    pub no_model_set: bool,
    /// A relay's ultimate point, measured on the same plant: only fits
    /// (and model-set members) that predict it within
    /// [`KU_TOLERANCE`] and [`PU_TOLERANCE`] are written (`commission
    /// --relay`).
    pub ultimate: Option<UltimatePoint>,
}

/// The ultimate point of a plant under proportional control: the gain
/// at the stability limit and the period of the oscillation there.
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct UltimatePoint {
    /// `Ku`.
    pub ku: f64,
    /// `Pu` (s).
    pub pu: f64,
}

/// How far a model's `Ku` may lie from the relay's, as a fraction: the
/// relay's own error (within 10 % at a noise of 2 % of its amplitude,
/// `tests/relay.rs`) and a linear model's of a plant whose gain moves
/// with the operating point, the relay's being another than the bump's.
pub const KU_TOLERANCE: f64 = 0.25;

/// How far a model's `Pu` may lie from the relay's: the period is the
/// better measured of the two (whole samples, no amplitude).
pub const PU_TOLERANCE: f64 = 0.15;

/// The sampled loop's ultimate point of `fit` at `sample_time` (the
/// plant's own sign taken as the controller's direction); `None` without a
/// phase crossover.
pub fn predicted_ultimate(fit: &Fit, sample_time: f64) -> Option<UltimatePoint> {
    let mut fit = fit.clone();
    fit.gain = fit.gain.abs();
    let plant = fit.model().ok()?.discretize(sample_time).ok()?;
    let margins =
        sim::stability::ClosedLoop::new(&plant).margins(pid_core::Gains::new(1.0, 0.0, 0.0).ok()?);
    match (margins.gain_margin, margins.phase_crossover) {
        (Some(ku), Some(omega)) if omega > 0.0 && ku.is_finite() => Some(UltimatePoint {
            ku,
            pu: std::f64::consts::TAU / omega,
        }),
        _ => None,
    }
}

impl UltimatePoint {
    /// Whether `predicted` lies within the tolerances of this measured
    /// point.
    pub fn admits(&self, predicted: Option<UltimatePoint>) -> bool {
        predicted.is_some_and(|p| {
            (p.ku / self.ku - 1.0).abs() <= KU_TOLERANCE
                && (p.pu / self.pu - 1.0).abs() <= PU_TOLERANCE
        })
    }
}

/// `fit`'s predicted ultimate point in words, against `measured`.
fn ultimate_words(fit: &Fit, sample_time: f64, measured: &UltimatePoint) -> String {
    match predicted_ultimate(fit, sample_time) {
        Some(p) => format!(
            "{} Ku {:.4} ({:+.1} %), Pu {:.3} s ({:+.1} %)",
            fit.structure.name(),
            p.ku,
            100.0 * (p.ku / measured.ku - 1.0),
            p.pu,
            100.0 * (p.pu / measured.pu - 1.0)
        ),
        None => format!("{} no phase crossover", fit.structure.name()),
    }
}

/// One fit as reported.
#[derive(Serialize, Clone, Debug)]
pub struct FitJson {
    /// `fopdt`, `sopdt`, `integrating`, `oscillatory`, `sopdt-zero`.
    pub kind: &'static str,
    /// Gain.
    pub gain: f64,
    /// Time constants (s); for `oscillatory` `[1/ω (s), ζ]`; for
    /// `sopdt-zero` `[τ1, τ2, β]` (s).
    pub time_constants: Vec<f64>,
    /// Dead time (s).
    pub dead_time: f64,
    /// Normalised RMS error.
    pub nrmse: f64,
    /// Akaike's criterion.
    pub aic: f64,
    /// Relative standard errors of gain, time constants, dead time.
    pub relative_std_errors: Vec<f64>,
    /// The parameters the record does not identify (on a search bound, or
    /// a relative standard error above 50 %), by their loop-file names.
    pub not_identified: Vec<&'static str>,
    /// The residuals' effective sample count (the standard errors' `N_eff`).
    pub effective_samples: f64,
}

impl From<&Fit> for FitJson {
    fn from(f: &Fit) -> Self {
        Self {
            kind: f.structure.name(),
            gain: f.gain,
            time_constants: f.time_constants.clone(),
            dead_time: f.dead_time,
            nrmse: f.nrmse,
            aic: f.aic,
            relative_std_errors: f.relative_std_errors.clone(),
            not_identified: f.unidentified(),
            effective_samples: f.effective_samples,
        }
    }
}

/// What `identify` reports.
#[derive(Serialize, Clone, Debug)]
pub struct IdentifyReport {
    /// Samples fitted (after resampling, when the record jittered).
    pub samples: usize,
    /// The record's sample time (s).
    pub sample_time: f64,
    /// The rest the deviations are taken from.
    pub u_rest: f64,
    /// The output's rest, as the loop file's `rest` gives it: `y` of the
    /// first row plus the chosen fit's offset where that is beyond twice
    /// its standard error.
    pub y_rest: f64,
    /// `y` of the first row, which the record's deviations (and every
    /// fit's offset) are taken from.
    pub y_first_row: f64,
    /// What reading the record did: separator, columns, repeated time
    /// stamps kept, resampling.
    pub reading: Reading,
    /// Every fit, best (least AIC) first.
    pub fits: Vec<FitJson>,
    /// The structure written to the loop file.
    pub chosen: &'static str,
    /// Every choice made for the user, one line each (also on stdout).
    pub choices: Vec<String>,
    /// The loop file written.
    pub loop_file: String,
}

/// Fits every structure to the record at `record_path`, writes the loop
/// file of the chosen fit to `out`, and the data against the fits to
/// `plot`.
///
/// # Errors
/// A bad record (one line naming the row), no fit, a write failure.
pub fn identify(
    record_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
    plot: Option<&Path>,
) -> Result<IdentifyReport> {
    identify_checked(record_path, request, out, plot, |_| Ok(Vec::new()))
}

/// [`identify`], with `check` run on the loop file's text before it is
/// written: its error writes nothing; the lines it returns join the
/// report's choices (`commission` verifies the loop on the device here).
///
/// # Errors
/// As [`identify`], and `check`'s.
pub fn identify_checked(
    record_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
    plot: Option<&Path>,
    check: impl FnOnce(&str) -> Result<Vec<String>>,
) -> Result<IdentifyReport> {
    let raw = read_record(record_path, &request.columns)?;
    let n = raw.t.len();
    let sample_time = raw.sample_time();
    let mut choices = Vec::new();
    let reading = &raw.reading;
    if !reading.repeated_time_kept_later.is_empty() {
        let lines = &reading.repeated_time_kept_later;
        choices.push(format!(
            "{} repeated time stamp{} (line {}{}): kept the later row, the value in force from then on",
            lines.len(),
            if lines.len() == 1 { "" } else { "s" },
            lines[0],
            if lines.len() > 1 { " and others" } else { "" }
        ));
    }
    if let Some(r) = &reading.resampled {
        choices.push(format!(
            "time stamps jitter: resampled onto the even grid of Δt = {sample_time} s ({} rows moved, by at most {:.3} s; y interpolated, u held)",
            r.rows_moved, r.largest_shift_s
        ));
    }
    let constant = raw.u.iter().all(|&u| u == raw.u[0]);
    let u_rest = match request.u_rest {
        Some(u) => u,
        None if constant => {
            if raw.u[0] == 0.0 {
                return Err(Error::invalid(format!(
                    "{}: u is 0 in every row: the record holds no step (--u-rest gives the input before the record, if the step was at its first row)",
                    record_path.display()
                )));
            }
            choices.push(format!(
                "u is {} from the first row on: taken as a step from 0 at the first row (--u-rest sets the input before the record)",
                raw.u[0]
            ));
            0.0
        }
        None if raw.u[0] == raw.u[1] => raw.u[0],
        None => 0.0,
    };
    if request.u_rest.is_some() && raw.u.iter().all(|&u| u == u_rest) {
        return Err(Error::invalid(format!(
            "{}: u is {u_rest} in every row, the --u-rest itself: the record holds no step",
            record_path.display()
        )));
    }
    let y_rest = raw.y[0];
    let record = Record {
        sample_time,
        u: raw.u.iter().map(|u| u - u_rest).collect(),
        y: raw.y.iter().map(|y| y - y_rest).collect(),
    };
    check_causal(&record, &raw, record_path)?;
    let fits =
        fit_all(&record).map_err(|e| Error::invalid(format!("{}: {e}", record_path.display())))?;
    let best_nrmse = fits.iter().map(|f| f.nrmse).fold(f64::INFINITY, f64::min);
    if best_nrmse.is_nan() || best_nrmse > MAX_NRMSE {
        return Err(Error::invalid(format!(
            "{}: the best fit leaves NRMSE {best_nrmse:.2} (above {MAX_NRMSE}: it explains {:.0} % of y's variation): \
             y does not follow u closely enough to identify a model — is it the output this input drives?",
            record_path.display(),
            100.0 * (1.0 - best_nrmse.min(1.0).powi(2))
        )));
    }
    // A relay's ultimate point rules out the fits that do not predict it:
    // the choice and the model set are made among the others.
    let all_fits = fits;
    let fits: Vec<Fit> = match &request.ultimate {
        None => all_fits.clone(),
        Some(measured) => {
            let kept: Vec<Fit> = all_fits
                .iter()
                .filter(|f| measured.admits(predicted_ultimate(f, sample_time)))
                .cloned()
                .collect();
            let words: Vec<String> = all_fits
                .iter()
                .map(|f| ultimate_words(f, sample_time, measured))
                .collect();
            if kept.is_empty() {
                return Err(Error::invalid(format!(
                    "{}: no fit of the record predicts the relay's ultimate point, Ku {:.4} and \
                     Pu {:.3} s, within {:.0} % and {:.0} % ({}): the plant is not linear over \
                     the bump's and the relay's range, or the two ran on other plants; nothing \
                     written",
                    record_path.display(),
                    measured.ku,
                    measured.pu,
                    100.0 * KU_TOLERANCE,
                    100.0 * PU_TOLERANCE,
                    words.join("; ")
                )));
            }
            choices.push(format!(
                "relay: Ku {:.4}, Pu {:.3} s measured; {} of {} fits predict them within {:.0} % \
                 and {:.0} % and are the ones chosen from ({})",
                measured.ku,
                measured.pu,
                kept.len(),
                all_fits.len(),
                100.0 * KU_TOLERANCE,
                100.0 * PU_TOLERANCE,
                words.join("; ")
            ));
            kept
        }
    };
    if let (Some(structure), Some(measured)) = (request.model, &request.ultimate)
        && let Some(fit) = all_fits.iter().find(|f| f.structure == structure)
        && !fits.iter().any(|f| f.structure == structure)
    {
        return Err(Error::invalid(format!(
            "--model {}: its fit does not predict the relay's ultimate point, Ku {:.4} and Pu \
             {:.3} s, within {:.0} % and {:.0} % ({}); nothing written",
            structure.name(),
            measured.ku,
            measured.pu,
            100.0 * KU_TOLERANCE,
            100.0 * PU_TOLERANCE,
            ultimate_words(fit, sample_time, measured)
        )));
    }
    let (chosen, why) = choose(&fits, request.model)?;
    choices.push(why);
    let best = &fits[chosen];
    // The rest the loop file gives a device: the level the chosen fit puts
    // the output at before the step, from the whole record, rather than the
    // first row's one sample of noise and quantisation — where the record
    // tells it: an offset within twice its standard error (the residuals'
    // RMS over √N_eff) is the fit's noise, and one below a millionth of the
    // output's change is the precision of an f32 device's values (6.6e-8 on
    // the QEMU board's exact record); the first row is kept.
    let residual_rms = (record
        .y
        .iter()
        .zip(&best.response)
        .map(|(y, fitted)| (y - fitted).powi(2))
        .sum::<f64>()
        / record.y.len() as f64)
        .sqrt();
    let change = record.y.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    let offset_bound =
        (2.0 * residual_rms / best.effective_samples.max(1.0).sqrt()).max(1e-6 * change);
    let rest_level = if best.offset.abs() > offset_bound {
        choices.push(format!(
            "rest y = {:.6}: y at the first row ({y_rest}) plus the {} fit's offset ({:+.6}, beyond twice its standard error and the values' precision, {offset_bound:.2e}), the rest level the whole record tells",
            y_rest + best.offset,
            best.structure.name(),
            best.offset
        ));
        y_rest + best.offset
    } else {
        choices.push(format!(
            "rest y = {y_rest}: y at the first row; the {} fit's offset ({:+.2e}) is within twice its standard error or the values' precision ({offset_bound:.2e})",
            best.structure.name(),
            best.offset
        ));
        y_rest
    };
    let setpoint = request.setpoint.unwrap_or_else(|| {
        let setpoint = default_setpoint(&record);
        choices.push(format!(
            "setpoint {setpoint:.4e}: a tenth of the output's range in the record, the way it moved (--setpoint sets the step the loop will run)"
        ));
        setpoint
    });
    let [lo, hi] = request.u_limits.unwrap_or_else(|| {
        let lo = record.u.iter().copied().fold(0.0f64, f64::min);
        let hi = record.u.iter().copied().fold(0.0f64, f64::max);
        choices.push(format!(
            "u_limits [{lo}, {hi}] from rest, [{}, {}] as recorded: the range the input covered (--u-limits sets the actuator's)",
            lo + u_rest,
            hi + u_rest
        ));
        [lo, hi]
    });
    let alternatives = plausible_alternatives(&fits, chosen);
    let names: Vec<&str> = alternatives.iter().map(|f| f.structure.name()).collect();
    let set = if request.no_model_set {
        choices.push(
            "no model set (--no-model-set): gains tuned on this file meet the constraint on its [plant] alone".into(),
        );
        String::new()
    } else {
        choices.push(format!(
            "model set: {} and its confidence region (±2σ along each principal axis){} (other fits of NRMSE within 1.5× the best + 0.01); tune certifies gains on every one (--no-model-set leaves it out)",
            best.structure.name(),
            if names.is_empty() {
                String::new()
            } else {
                format!(", with {} as [[plant.alternatives]]", names.join(", "))
            },
        ));
        let admitted = |fit: &Fit| {
            request
                .ultimate
                .is_none_or(|m| m.admits(predicted_ultimate(fit, sample_time)))
        };
        let (set, dropped) = model_set_toml(best, &alternatives, sample_time, admitted);
        if dropped > 0 {
            choices.push(format!(
                "model set: {dropped} of the confidence region's points left out, their \
                 ultimate point beyond the relay's tolerances"
            ));
        }
        set
    };
    let text_with = |samples| {
        loop_toml(
            best,
            samples,
            setpoint,
            [lo, hi],
            sample_time,
            record_path,
            [u_rest, rest_level],
        ) + &set
    };
    // Read back as every other command reads it: a file they would refuse
    // (a flag or a record beyond the loop file's limits) is refused here,
    // before anything is written.
    // (`from_text` derives the loop too, as `--config` does.)
    let read_back = |text: &str| {
        TrainConfig::resolved_from_text(text, out, "default", sim::Case::Two).map_err(|e| {
            Error::invalid(format!(
                "{}: the loop file it gives would be refused ({e}); nothing written",
                record_path.display()
            ))
        })
    };
    let mut text = text_with(request.samples);
    let derived = read_back(&text)?.1.setup.test.samples;
    if let (None, Some(cap)) = (request.samples, request.max_samples)
        && derived > cap
    {
        choices.push(format!(
            "samples {cap}: the derived episode of {derived} samples is longer than the device holds; T is its buffer"
        ));
        text = text_with(Some(cap));
        read_back(&text)?;
    }
    choices.extend(check(&text)?);
    write_file(out, text.as_bytes())?;
    if let Some(path) = plot {
        draw(path, &raw, &fits, chosen, y_rest, u_rest)?;
    }
    Ok(IdentifyReport {
        samples: n,
        sample_time,
        u_rest,
        y_rest: rest_level,
        y_first_row: y_rest,
        reading: raw.reading.clone(),
        fits: all_fits.iter().map(FitJson::from).collect(),
        chosen: best.structure.name(),
        choices,
        loop_file: text,
    })
}

/// The largest NRMSE of a fit identify writes: above it the model
/// explains less than three quarters of the output's variation (`1 −
/// NRMSE²`), which is a record of noise or of an output the input does not
/// drive (pure noise fitted at 0.99 and was written). The mismatch
/// benchmark's noisy records fit at 0.02–0.1.
pub const MAX_NRMSE: f64 = 0.5;

/// Most of the output's change a record may show before its input's step
/// (from rest, as a fraction of its largest change over the record).
pub const MAX_CHANGE_BEFORE_STEP: f64 = 0.5;

/// Refuses a record whose output moves before its input does: by more than
/// [`MAX_CHANGE_BEFORE_STEP`] of its largest change before the first row
/// where `u` leaves rest (shifted columns, or no step test from rest: an
/// output moving ahead of the input fitted at NRMSE 0.18 and was written).
/// A step at the first row leaves nothing before it to check.
fn check_causal(record: &Record, raw: &RawRecord, path: &Path) -> Result<()> {
    let Some(step) = record.u.iter().position(|&u| u != 0.0) else {
        return Ok(());
    };
    let largest = record.y.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    let (row, before) = record.y[..step]
        .iter()
        .enumerate()
        .fold(
            (0, 0.0f64),
            |(r, m), (k, y)| if y.abs() > m { (k, y.abs()) } else { (r, m) },
        );
    if step >= 2 && largest > 0.0 && before > MAX_CHANGE_BEFORE_STEP * largest {
        return Err(Error::invalid(format!(
            "{}: y moves before u does — by {:.0} % of its largest change at t = {} s, before u leaves rest at t = {} s: \
             a step test starts from rest (are the columns shifted, or y not this input's output?)",
            path.display(),
            100.0 * before / largest,
            raw.t[row],
            raw.t[step]
        )));
    }
    Ok(())
}

/// A tenth of the output's range in `record`, signed as the output moved
/// at the end (or at its largest change): a step the recorded inputs
/// reached, well inside the range the record shows the plant in.
fn default_setpoint(record: &Record) -> f64 {
    let (lo, hi) = record
        .y
        .iter()
        .fold((0.0f64, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    let end = record.y.last().copied().unwrap_or(0.0);
    let peak = if hi >= -lo { hi } else { lo };
    let direction = if end.abs() > 0.1 * (hi - lo) {
        end
    } else {
        peak
    };
    0.1 * (hi - lo) * direction.signum()
}

/// The fit to write and why, in one line: `model` if asked for, else the
/// least AIC among the fits whose every parameter is identified, else the
/// least AIC (said).
///
/// # Errors
/// [`Error::Invalid`] when the asked structure did not fit.
fn choose(fits: &[Fit], model: Option<Structure>) -> Result<(usize, String)> {
    let describe = |f: &Fit| {
        let unknown = f.unidentified();
        if unknown.is_empty() {
            String::new()
        } else {
            format!(" (not identified: {})", unknown.join(", "))
        }
    };
    if let Some(structure) = model {
        let k = fits
            .iter()
            .position(|f| f.structure == structure)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "--model {}: that structure did not fit",
                    structure.name()
                ))
            })?;
        return Ok((
            k,
            format!(
                "model {}: as --model asks{}",
                structure.name(),
                describe(&fits[k])
            ),
        ));
    }
    match fits.iter().position(|f| f.unidentified().is_empty()) {
        Some(0) => Ok((
            0,
            format!(
                "model {}: least AIC, every parameter identified (--model chooses another)",
                fits[0].structure.name()
            ),
        )),
        Some(k) => Ok((
            k,
            format!(
                "model {}: least AIC among the fits whose every parameter the record identifies; {} has less{} (--model chooses)",
                fits[k].structure.name(),
                fits[0].structure.name(),
                describe(&fits[0])
            ),
        )),
        None => Ok((
            0,
            format!(
                "model {}: least AIC, but no fit has every parameter identified{}: treat the model as uncertain (--model chooses)",
                fits[0].structure.name(),
                describe(&fits[0])
            ),
        )),
    }
}

/// A fit is a plausible alternative to the chosen one when its NRMSE is
/// within this factor of the best fit's plus [`ALTERNATIVE_SLACK`]: the
/// record does not tell them apart much better than that (quantisation and
/// drift alone move NRMSE by tens of per cent).
pub const ALTERNATIVE_NRMSE: f64 = 1.5;

/// The absolute part of the plausibility rule: 1 % of the output's spread,
/// about what a sensor's resolution hides on a clean record (a heater
/// logged at 0.32 °C over a 30 °C rise: its FOPDT fit, NRMSE 0.022 beside
/// the SOPDT's 0.013, is one the record does not rule out, and gains tuned
/// on the SOPDT alone were unstable on it).
pub const ALTERNATIVE_SLACK: f64 = 0.01;

/// The fits other than `chosen` whose NRMSE is within
/// [`ALTERNATIVE_NRMSE`] of the best.
fn plausible_alternatives(fits: &[Fit], chosen: usize) -> Vec<&Fit> {
    let best = fits.iter().map(|f| f.nrmse).fold(f64::INFINITY, f64::min);
    fits.iter()
        .enumerate()
        .filter(|&(k, f)| k != chosen && f.nrmse <= ALTERNATIVE_NRMSE * best + ALTERNATIVE_SLACK)
        .map(|(_, f)| f)
        .collect()
}

/// A fit's `[plant]` keys (without `dead_time`).
fn plant_keys(fit: &Fit) -> String {
    match fit.structure {
        Structure::Fopdt => format!(
            "kind = \"fopdt\"\ngain = {:?}\ntime_constant = {:?}\n",
            fit.gain, fit.time_constants[0]
        ),
        Structure::Sopdt => format!(
            "kind = \"sopdt\"\ngain = {:?}\ntime_constants = [{:?}, {:?}]\n",
            fit.gain, fit.time_constants[0], fit.time_constants[1]
        ),
        Structure::Integrating => format!(
            "kind = \"integrating\"\ngain = {:?}\nlag = {:?}\n",
            fit.gain, fit.time_constants[0]
        ),
        Structure::Oscillatory => format!(
            "kind = \"sopdt\"\ngain = {:?}\nomega = {:?}\nzeta = {:?}\n",
            fit.gain,
            1.0 / fit.time_constants[0],
            fit.time_constants[1]
        ),
        Structure::SopdtZero => {
            let (t1, t2, beta) = (
                fit.time_constants[0],
                fit.time_constants[1],
                fit.time_constants[2],
            );
            format!(
                "# {:?} (βs + 1)/((τ1 s + 1)(τ2 s + 1)), τ = [{t1:?}, {t2:?}] s, β = {beta:?} s\n\
                 kind = \"tf\"\nnum = [{:?}, {:?}]\nden = [{:?}, {:?}, 1.0]\n",
                fit.gain,
                fit.gain * beta,
                fit.gain,
                t1 * t2,
                t1 + t2
            )
        }
    }
}

/// How far out the model set reaches along each principal axis of the
/// chosen fit's confidence region, in standard deviations.
pub const PRINCIPAL_DISTANCE: f64 = 2.0;

/// The model set: the chosen fit at ±[`PRINCIPAL_DISTANCE`] standard
/// deviations along each principal axis of its confidence region (the
/// record's own uncertainty, correlations included: an SOPDT's second lag
/// and its dead time trade against each other, and a box of each one's
/// error would hold corners the record rules out), and every plausible
/// other fit, each as `[[plant.alternatives]]`.
/// Points for which `admitted` is false are left out; returns the text
/// and how many were.
fn model_set_toml(
    best: &Fit,
    alternatives: &[&Fit],
    sample_time: f64,
    admitted: impl Fn(&Fit) -> bool,
) -> (String, usize) {
    let mut dropped = 0;
    let mut text = String::from(
        "\n# The model set: tune certifies gains on every plant of it (docs/LOOP.md).\n",
    );
    let with = |point: &[f64]| {
        let mut fit = best.clone();
        fit.gain = point[0];
        fit.time_constants = point[1..point.len() - 1].to_vec();
        fit.dead_time = point[point.len() - 1];
        fit
    };
    for (k, point) in best
        .principal_points(PRINCIPAL_DISTANCE, sample_time)
        .iter()
        .enumerate()
    {
        let fit = with(point);
        if !admitted(&fit) {
            dropped += 1;
            continue;
        }
        text.push_str(&format!(
            "\n# The {} fit {}{PRINCIPAL_DISTANCE}σ along principal axis {} of its confidence region.\n\
             [[plant.alternatives]]\n{}dead_time = {:?}\n",
            best.structure.name(),
            if k % 2 == 0 { "−" } else { "+" },
            k / 2 + 1,
            plant_keys(&fit),
            fit.dead_time
        ));
    }
    for fit in alternatives {
        text.push_str(&format!(
            "\n# {} fit, NRMSE {:.4}.\n[[plant.alternatives]]\n{}dead_time = {:?}\n",
            fit.structure.name(),
            fit.nrmse,
            plant_keys(fit),
            fit.dead_time
        ));
    }
    (text, dropped)
}

fn loop_toml(
    best: &Fit,
    samples: Option<u32>,
    setpoint: f64,
    [lo, hi]: [f64; 2],
    dt: f64,
    source: &Path,
    [u_rest, y_rest]: [f64; 2],
) -> String {
    let plant = plant_keys(best);
    let samples = samples.map_or(String::new(), |n| format!("samples = {n}\n"));
    format!(
        "# Identified by `pidtune identify {}`: {} fit, NRMSE {:.4}.\n\
         # Signals are deviations from the rest the fit found before the step (loop.rest).\n\
         [plant]\n{plant}dead_time = {:?}\n\n\
         [loop]\nsample_time = {dt:?}\n{samples}setpoint = {setpoint:?}\nu_limits = [{lo:?}, {hi:?}]\n\
         rest = [{u_rest:?}, {y_rest:?}]\n",
        source.display(),
        best.structure.name(),
        best.nrmse,
        best.dead_time,
    )
}

/// Draws the record against its fits (`--plot`).
fn draw(
    path: &Path,
    raw: &RawRecord,
    fits: &[Fit],
    chosen: usize,
    y_rest: f64,
    u_rest: f64,
) -> Result<()> {
    let responses: Vec<Vec<f64>> = fits
        .iter()
        .map(|f| f.response.iter().map(|m| m + y_rest).collect())
        .collect();
    // The chosen fit first, in the colour of a fit; the others after it.
    let order = std::iter::once(chosen).chain((0..fits.len()).filter(|&k| k != chosen));
    // One colour per structure, so that every fit is drawn.
    let colors: [_; sim::identify::Structure::ALL.len()] = [
        palette::RED,
        palette::GREEN,
        palette::ORANGE,
        palette::PURPLE,
        palette::BROWN,
    ];
    let curves = order
        .zip(colors)
        .map(|(k, color)| FitCurve {
            label: format!(
                "{} fit, NRMSE {:.4}{}",
                fits[k].structure.name(),
                fits[k].nrmse,
                if k == chosen { " (chosen)" } else { "" }
            ),
            response: &responses[k],
            color,
        })
        .collect();
    let figure = IdentifyFigure {
        t: &raw.t,
        y: &raw.y,
        u: &raw.u,
        u_rest,
        fits: curves,
    };
    atomically(path, |temporary| Ok(identify_figure(temporary, &figure)?))
}
