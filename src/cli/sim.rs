//! `hilbridge sim run SCENARIO`: the scenario runner, offline and as fast as it can, writing
//! CSV and an eight-channel strip chart like the seeds' recorder, with a progress bar.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};

use super::number;
use hilbridge::chart::{self, Channel};
use hilbridge::scenario::{self, COLUMNS, Sample};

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

pub(super) fn run(path: &Path, csv: Option<&Path>, svg: Option<&Path>) -> Result<ExitCode> {
    let scenario = scenario::load(path)?;
    let mut writer = csv
        .map(|p| {
            File::create(p).map(BufWriter::new).with_context(|| format!("cannot create {}", p.display()))
        })
        .transpose()?;
    if let Some(out) = writer.as_mut() {
        let header: Vec<&str> = COLUMNS.iter().map(|(name, _)| *name).collect();
        writeln!(out, "{}", header.join(","))?;
    }
    let mut rows: Vec<Sample> = Vec::new();
    let mut write_error = None;
    let progress = indicatif::ProgressBar::new(1000);
    let started = Instant::now();
    let sub = scenario::run(
        &scenario,
        |sample| {
            if let Some(out) = writer.as_mut()
                && let Err(e) = write_row(out, sample)
            {
                write_error.get_or_insert(e);
            }
            if svg.is_some() {
                rows.push(*sample);
            }
        },
        |done| progress.set_position((done * 1000.0) as u64),
    )?;
    progress.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    if let Some(error) = write_error {
        return Err(error).context("writing the csv");
    }
    if let Some(mut out) = writer {
        out.flush()?;
    }
    if let Some(svg_path) = svg {
        write_chart(&scenario, &rows, svg_path)?;
    }
    let last = scenario::sample(&sub);
    let at = |name: &str| number(last[scenario::column(name).expect("a known column")]);
    println!(
        "{}: {} s simulated in {:.3} s ({:.0}x real time); depth {} ft, pitch {}°, heading {}°, speed {} kn",
        scenario.name,
        number(scenario.duration_s),
        elapsed,
        scenario.duration_s / elapsed.max(1e-9),
        at("depth_ft"),
        at("pitch_deg"),
        at("heading_deg"),
        at("speed_through_water_kn"),
    );
    Ok(ExitCode::SUCCESS)
}

fn write_row(out: &mut impl Write, sample: &Sample) -> std::io::Result<()> {
    for (i, value) in sample.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        write!(out, "{value}")?;
    }
    out.write_all(b"\n")
}

fn write_chart(scenario: &scenario::Scenario, rows: &[Sample], path: &Path) -> Result<()> {
    let columns: Vec<usize> = if scenario.chart.is_empty() {
        DEFAULT_CHART.iter().filter_map(|name| scenario::column(name)).collect()
    } else {
        scenario.chart.clone()
    };
    let time: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let series: Vec<Vec<f64>> = columns.iter().map(|&c| rows.iter().map(|r| r[c]).collect()).collect();
    let channels: Vec<Channel> = columns
        .iter()
        .zip(&series)
        .map(|(&c, samples)| Channel { name: COLUMNS[c].0, unit: COLUMNS[c].1, samples })
        .collect();
    let svg =
        chart::strip_chart_svg(&format!("{}: {}", scenario.name, scenario.description), &time, &channels)?;
    std::fs::write(path, svg).with_context(|| format!("cannot write {}", path.display()))
}
