//! `hilbridge sim run SCENARIO`: the scenario runner, offline and as fast as it can, writing
//! CSV and an eight-channel strip chart like the seeds' recorder, with a progress bar. A
//! `[scenario]` file runs the UTNRS submersible, an `[rov_scenario]` file the SUB 300.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};

use super::number;
use super::output::PendingFile;
use hilbridge::chart::{self, Channel};
use hilbridge::scenario::{self, AnyScenario, COLUMNS, auv, rov};

/// The chart's channels when the scenario names none.
const DEFAULT_CHART: [&str; 8] = [
    "depth_ft",
    "depth_rate_ft_min",
    "pitch_deg",
    "roll_deg",
    "heading_deg",
    "speed_through_water_kn",
    "stern_angle_deg",
    "rudder_angle_deg",
];

/// Where `sim run` writes: a CSV and a chart, `--force`.
pub(super) struct Files<'a> {
    pub csv: Option<&'a Path>,
    pub svg: Option<&'a Path>,
    pub force: bool,
}

/// Sorts `-o` files by extension: `.csv` is the table, `.svg` or `.png` the chart (`chart`,
/// the deprecated `--svg`/`--chart`, adds one with a warning); one of each at most.
pub(super) fn sort_outputs(
    outputs: &[PathBuf],
    chart: Option<&PathBuf>,
) -> Result<(Option<PathBuf>, Option<PathBuf>)> {
    let (mut csv, mut svg) = (None, None);
    if let Some(chart) = chart {
        eprintln!(
            "warning: sim run --svg and --chart are deprecated, use -o {} (the chart's format by its extension)",
            chart.display()
        );
    }
    for path in outputs.iter().chain(chart) {
        let slot = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
            &mut csv
        } else if path.extension().is_some() && chart::Format::of(path).is_some() {
            &mut svg
        } else {
            anyhow::bail!(
                "-o {}: sim run writes a .csv table and a .svg or .png chart, by extension (hint: -o dive.csv -o dive.svg)",
                path.display()
            );
        };
        if let Some(before) = slot.replace(path.clone()) {
            anyhow::bail!(
                "-o {} and -o {} are both the same kind of output (hint: one .csv and one .svg or .png)",
                Path::new(&before).display(),
                path.display()
            );
        }
    }
    Ok((csv, svg))
}

pub(super) fn run(path: &Path, files: Files) -> Result<ExitCode> {
    let outputs: Vec<&Path> = files.csv.into_iter().chain(files.svg).collect();
    super::output::check(&[path], &outputs, files.force)?;
    let Files { csv, svg, .. } = files;
    let scenario = match scenario::load_any(path)? {
        AnyScenario::Submersible(scenario) => scenario,
        AnyScenario::Rov(scenario) => return run_rov(&scenario, csv, svg),
        AnyScenario::Auv(scenario) => return run_auv(&scenario, csv, svg),
    };
    let chart = chart_columns(&scenario.chart, &DEFAULT_CHART, scenario::column);
    let title = format!("{}: {}", scenario.name, scenario.description);
    let duration_s = scenario.duration_s;
    let output = Output { columns: &COLUMNS, chart, title, csv, svg, duration_s };
    let (last, elapsed) =
        output.write(|on_row, on_progress| scenario::run(&scenario, |s| on_row(s), on_progress))?;
    let at = |name: &str| number(last[scenario::column(name).expect("a known column")]);
    out!(
        "{}: {} s simulated in {:.3} s ({:.0}x real time); depth {} ft, pitch {}°, heading {}°, speed {} kn",
        scenario.name,
        number(scenario.duration_s),
        elapsed,
        scenario.duration_s / elapsed.max(1e-9),
        at("depth_ft"),
        at("pitch_deg"),
        at("heading_deg"),
        at("speed_through_water_kn"),
    )?;
    Ok(ExitCode::SUCCESS)
}

fn run_rov(scenario: &rov::RovScenario, csv: Option<&Path>, svg: Option<&Path>) -> Result<ExitCode> {
    let chart = chart_columns(&scenario.chart, &rov::DEFAULT_CHART, rov::column);
    let title = format!("{}: {}", scenario.name, scenario.description);
    let duration_s = scenario.duration_s;
    let output = Output { columns: &rov::COLUMNS, chart, title, csv, svg, duration_s };
    let (last, elapsed) =
        output.write(|on_row, on_progress| rov::run(scenario, |s| on_row(s), on_progress))?;
    let rounded = |name: &str| (last[rov::column(name).expect("a known column")] * 100.0).round() / 100.0;
    let at = |name: &str| number(rounded(name));
    let bearing = |name: &str| number(rounded(name).rem_euclid(360.0));
    out!(
        "{}: {} s simulated in {:.3} s ({:.0}x real time); depth {} m, heading {}° (setpoint {}°), station error {} m",
        scenario.name,
        number(scenario.duration_s),
        elapsed,
        scenario.duration_s / elapsed.max(1e-9),
        at("depth_m"),
        bearing("heading_deg"),
        bearing("heading_setpoint_deg"),
        at("station_error_m"),
    )?;
    Ok(ExitCode::SUCCESS)
}

fn run_auv(scenario: &auv::AuvScenario, csv: Option<&Path>, svg: Option<&Path>) -> Result<ExitCode> {
    let chart = chart_columns(&scenario.chart, &auv::DEFAULT_CHART, auv::column);
    let title = format!("{}: {}", scenario.name, scenario.description);
    let duration_s = scenario.duration_s;
    let output = Output { columns: &auv::COLUMNS, chart, title, csv, svg, duration_s };
    let (last, elapsed) =
        output.write(|on_row, on_progress| auv::run(scenario, |s| on_row(s), on_progress))?;
    let at = |name: &str| number((last[auv::column(name).expect("a known column")] * 100.0).round() / 100.0);
    out!(
        "{}: {} s simulated in {:.3} s ({:.0}x real time); depth {} m, heading {}°, speed {} m/s, rpm {}",
        scenario.name,
        number(scenario.duration_s),
        elapsed,
        scenario.duration_s / elapsed.max(1e-9),
        at("depth_m"),
        at("heading_deg"),
        at("speed_m_s"),
        at("rpm"),
    )?;
    Ok(ExitCode::SUCCESS)
}

/// The chart's columns: the scenario's, else the default ones.
fn chart_columns(chosen: &[usize], default: &[&str], column: fn(&str) -> Option<usize>) -> Vec<usize> {
    if chosen.is_empty() { default.iter().filter_map(|name| column(name)).collect() } else { chosen.to_vec() }
}

/// Where a scenario's rows go: the CSV, and the strip chart of the chosen columns.
struct Output<'a> {
    columns: &'a [(&'a str, &'a str)],
    chart: Vec<usize>,
    title: String,
    csv: Option<&'a Path>,
    svg: Option<&'a Path>,
    duration_s: f64,
}

/// Rows a chart keeps at most: a chart needs no more points than it has pixels across, so a
/// long scenario's chart data stays bounded (every other row is dropped when it fills).
const CHART_ROWS: usize = 4096;

/// The rows a chart is drawn from, thinned as they come so memory stays bounded.
#[derive(Default)]
struct ChartRows {
    rows: Vec<Vec<f64>>,
    stride: usize,
    seen: usize,
}

impl ChartRows {
    fn push(&mut self, sample: &[f64]) {
        let stride = self.stride.max(1);
        if self.seen.is_multiple_of(stride) {
            self.rows.push(sample.to_vec());
            if self.rows.len() == CHART_ROWS {
                self.rows = std::mem::take(&mut self.rows).into_iter().step_by(2).collect();
                self.stride = stride * 2;
            }
        }
        self.seen += 1;
    }
}

/// A progress bar in simulated seconds with the rate and the time left, on a terminal only.
fn progress_bar(duration_s: f64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(duration_s.ceil().max(1.0) as u64);
    let style = indicatif::ProgressStyle::with_template(
        "simulating [{bar:40}] {pos}/{len} s simulated ({percent}%), {elapsed} so far, ETA {eta}",
    )
    .expect("a valid template")
    .progress_chars("=> ");
    bar.set_style(style);
    bar
}

impl Output<'_> {
    /// Runs `simulate` (which hands every row and the fraction done to its two callbacks) with
    /// a progress bar, writes the CSV and the chart; returns its result and the seconds it took.
    fn write<T, E>(
        &self,
        simulate: impl FnOnce(&mut dyn FnMut(&[f64]), &mut dyn FnMut(f64)) -> Result<T, E>,
    ) -> Result<(T, f64)>
    where
        E: std::error::Error + Send + Sync + 'static,
    {
        let mut csv = self.csv.map(PendingFile::create).transpose()?;
        let mut writer = csv.as_mut().map(PendingFile::writer);
        if let Some(out) = writer.as_mut() {
            let header: Vec<&str> = self.columns.iter().map(|(name, _)| *name).collect();
            writeln!(out, "{}", header.join(","))?;
        }
        let mut rows = ChartRows::default();
        let mut write_error = None;
        let progress = progress_bar(self.duration_s);
        let started = Instant::now();
        let result = simulate(
            &mut |sample| {
                if let Some(out) = writer.as_mut()
                    && let Err(e) = write_row(out, sample)
                {
                    write_error.get_or_insert(e);
                }
                if self.svg.is_some() {
                    rows.push(sample);
                }
            },
            &mut |done| progress.set_position((done * progress.length().unwrap_or(1) as f64) as u64),
        )?;
        progress.finish_and_clear();
        let elapsed = started.elapsed().as_secs_f64();
        if let Some(error) = write_error {
            return Err(error).context("writing the csv");
        }
        if let Some(file) = csv {
            file.commit()?;
        }
        if let Some(svg_path) = self.svg {
            self.write_chart(&rows.rows, svg_path)?;
        }
        Ok((result, elapsed))
    }

    fn write_chart(&self, rows: &[Vec<f64>], path: &Path) -> Result<()> {
        let time: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        let series: Vec<Vec<f64>> = self.chart.iter().map(|&c| rows.iter().map(|r| r[c]).collect()).collect();
        let channels: Vec<Channel> = self
            .chart
            .iter()
            .zip(&series)
            .map(|(&c, samples)| Channel { name: self.columns[c].0, unit: self.columns[c].1, samples })
            .collect();
        let format = chart::Format::of(path).expect("sorted by extension on the command line");
        super::output::write_file(path, &chart::strip_chart(format, &self.title, &time, &channels)?)
    }
}

fn write_row(out: &mut impl Write, sample: &[f64]) -> std::io::Result<()> {
    for (i, value) in sample.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        write!(out, "{value}")?;
    }
    out.write_all(b"\n")
}
