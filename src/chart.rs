//! Strip charts like the seeds' eight-channel recorder: one stacked strip per channel over a
//! shared time axis, written as SVG with plotters.

use plotters::prelude::*;

/// One recorded channel: its name, unit and samples (one per time point).
#[derive(Clone, Copy, Debug)]
pub struct Channel<'a> {
    /// The channel's name.
    pub name: &'a str,
    /// The unit of its samples.
    pub unit: &'a str,
    /// The samples, as many as there are time points.
    pub samples: &'a [f64],
}

/// Why a chart could not be drawn.
#[derive(Debug)]
pub struct ChartError(pub String);

impl std::fmt::Display for ChartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot draw the chart: {}", self.0)
    }
}

impl std::error::Error for ChartError {}

const STRIP_HEIGHT: u32 = 130;
const WIDTH: u32 = 1100;

/// An SVG strip chart of `channels` against `time_s`, titled `title`.
pub fn strip_chart_svg(title: &str, time_s: &[f64], channels: &[Channel<'_>]) -> Result<String, ChartError> {
    if channels.is_empty() || time_s.len() < 2 {
        return Err(ChartError("it needs at least one channel and two time points".into()));
    }
    let mut svg = String::new();
    {
        let height = 40 + STRIP_HEIGHT * channels.len() as u32;
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let (header, body) = root.split_vertically(40);
        header
            .draw(&Text::new(title.to_owned(), (10, 10), ("sans-serif", 20).into_font()))
            .map_err(draw_error)?;
        let strips = body.split_evenly((channels.len(), 1));
        let (t0, t1) = (time_s[0], time_s[time_s.len() - 1]);
        for (index, (strip, channel)) in strips.iter().zip(channels).enumerate() {
            draw_strip(strip, channel, time_s, (t0, t1), index + 1 == channels.len())?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    channel: &Channel<'_>,
    time_s: &[f64],
    (t0, t1): (f64, f64),
    last: bool,
) -> Result<(), ChartError> {
    let finite = channel.samples.iter().copied().filter(|v| v.is_finite());
    let (low, high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    let (low, high) = if low.is_finite() { (low, high) } else { (0.0, 1.0) };
    let pad = ((high - low) * 0.08).max(1e-6 * high.abs().max(1.0));
    let mut chart = ChartBuilder::on(area)
        .margin(4)
        .x_label_area_size(if last { 28 } else { 6 })
        .y_label_area_size(70)
        .caption(format!("{} [{}]", channel.name, channel.unit), ("sans-serif", 14))
        .build_cartesian_2d(t0..t1, (low - pad)..(high + pad))
        .map_err(draw_error)?;
    let mut mesh = chart.configure_mesh();
    mesh.y_labels(4).x_labels(10);
    if last {
        mesh.x_desc("time [s]");
    } else {
        mesh.x_label_formatter(&|_| String::new());
    }
    mesh.draw().map_err(draw_error)?;
    let points = time_s.iter().copied().zip(channel.samples.iter().copied()).filter(|(_, v)| v.is_finite());
    chart.draw_series(LineSeries::new(points, &BLUE)).map_err(draw_error)?;
    Ok(())
}

fn draw_error<E: std::fmt::Debug>(error: E) -> ChartError {
    ChartError(format!("{error:?}").to_lowercase())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_every_channel_with_its_name() {
        let time: Vec<f64> = (0..50).map(f64::from).collect();
        let a: Vec<f64> = time.iter().map(|t| t.sin()).collect();
        let b: Vec<f64> = time.iter().map(|t| t * 2.0).collect();
        let channels = [
            Channel { name: "pitch", unit: "deg", samples: &a },
            Channel { name: "depth", unit: "ft", samples: &b },
        ];
        let svg = strip_chart_svg("test run", &time, &channels).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("pitch [deg]") && svg.contains("depth [ft]") && svg.contains("test run"));
        assert_eq!(svg.matches("stroke=\"#0000FF\"").count(), 2, "one blue trace per channel");
    }
}
