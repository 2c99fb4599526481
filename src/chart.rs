//! Strip charts like the seeds' eight-channel recorder: one stacked strip per channel over a
//! shared time axis, drawn with plotters as SVG text or PNG bytes (the caller writes them).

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

/// The chart's size in pixels for `strips` strips.
pub fn chart_size(strips: usize) -> (u32, u32) {
    (WIDTH, 40 + STRIP_HEIGHT * strips as u32)
}

/// How a chart file is written, by its name's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.svg`, or a name without an extension.
    Svg,
    /// `.png`.
    Png,
}

impl Format {
    /// The format a chart file's name asks for; `None` for an extension that is neither.
    pub fn of(path: &std::path::Path) -> Option<Format> {
        match path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
            None | Some("svg") => Some(Format::Svg),
            Some("png") => Some(Format::Png),
            Some(_) => None,
        }
    }
}

/// The strip chart in `format`'s bytes.
pub fn strip_chart(
    format: Format,
    title: &str,
    time_s: &[f64],
    channels: &[Channel<'_>],
) -> Result<Vec<u8>, ChartError> {
    match format {
        Format::Svg => strip_chart_svg(title, time_s, channels).map(String::into_bytes),
        Format::Png => strip_chart_png(title, time_s, channels),
    }
}

/// An SVG strip chart of `channels` against `time_s`, titled `title`.
pub fn strip_chart_svg(title: &str, time_s: &[f64], channels: &[Channel<'_>]) -> Result<String, ChartError> {
    check(time_s, channels)?;
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, chart_size(channels.len())).into_drawing_area(),
        title,
        time_s,
        channels,
    )?;
    Ok(svg)
}

/// The same chart as a PNG image (8-bit RGB), its text set in the embedded DejaVu Sans.
pub fn strip_chart_png(title: &str, time_s: &[f64], channels: &[Channel<'_>]) -> Result<Vec<u8>, ChartError> {
    check(time_s, channels)?;
    let (width, height) = chart_size(channels.len());
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area(), title, time_s, channels)?;
    let mut png_bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut png_bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(draw_error)?;
    writer.write_image_data(&rgb).map_err(draw_error)?;
    writer.finish().map_err(draw_error)?;
    Ok(png_bytes)
}

fn check(time_s: &[f64], channels: &[Channel<'_>]) -> Result<(), ChartError> {
    if channels.is_empty() || time_s.len() < 2 {
        return Err(ChartError("it needs at least one channel and two time points".into()));
    }
    if let Some(index) = time_s.iter().position(|t| !t.is_finite()) {
        return Err(ChartError(format!(
            "time point {} is {}, not a time (hint: a damaged source)",
            index + 1,
            time_s[index]
        )));
    }
    if time_s[time_s.len() - 1] <= time_s[0] {
        return Err(ChartError("its times do not advance: the last is not after the first".into()));
    }
    Ok(())
}

/// A strip's value range with room around it: 8 % of the span, or for a flat channel one unit
/// (or a tenth of its value) each way, so its axis reads `1.9 / 2.0 / 2.1`, not `2.0 / 2.0 / 2.0`.
fn padded_range(samples: &[f64]) -> (f64, f64) {
    let finite = samples.iter().copied().filter(|v| v.is_finite());
    let (low, high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    let (low, high) = if low.is_finite() { (low, high) } else { (0.0, 1.0) };
    let span = high - low;
    if span <= 1e-9 * high.abs().max(1.0) {
        let pad = if high.abs() >= 10.0 { 0.1 * high.abs() } else { 1.0 };
        return (low - pad, high + pad);
    }
    (low - 0.08 * span, high + 0.08 * span)
}

/// A y-axis label: as few decimals as the axis's span needs, and never `-0`.
fn axis_label(value: f64, span: f64) -> String {
    let decimals = (2.0 - span.abs().max(1e-12).log10().floor()).clamp(0.0, 9.0) as usize;
    let text = format!("{value:.decimals$}");
    let zero = text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.');
    if zero { text.trim_start_matches('-').to_owned() } else { text }
}

/// Registers the embedded DejaVu Sans as the charts' "sans-serif", once: plotters measures
/// (and for bitmaps draws) text with it, so a chart looks the same on every machine.
fn register_font() -> Result<(), ChartError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let registered = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if registered { Ok(()) } else { Err(ChartError("the embedded font does not load".into())) }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    time_s: &[f64],
    channels: &[Channel<'_>],
) -> Result<(), ChartError> {
    register_font()?;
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
    root.present().map_err(draw_error)
}

fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    channel: &Channel<'_>,
    time_s: &[f64],
    (t0, t1): (f64, f64),
    last: bool,
) -> Result<(), ChartError> {
    let (low, high) = padded_range(channel.samples);
    let caption = if channel.unit.is_empty() {
        channel.name.to_owned()
    } else {
        format!("{} [{}]", channel.name, channel.unit)
    };
    let mut chart = ChartBuilder::on(area)
        .margin(4)
        .x_label_area_size(if last { 28 } else { 6 })
        .y_label_area_size(70)
        .caption(caption, ("sans-serif", 14))
        .build_cartesian_2d(t0..t1, low..high)
        .map_err(draw_error)?;
    let mut mesh = chart.configure_mesh();
    let label = |v: &f64| axis_label(*v, high - low);
    mesh.y_labels(4).x_labels(10).y_label_formatter(&label);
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
    fn times_that_are_not_numbers_or_do_not_advance_are_refused_and_flat_channels_read_plainly() {
        let samples = [1.0, 2.0, 3.0];
        let channel = [Channel { name: "x", unit: "m", samples: &samples }];
        for times in [[0.0, f64::INFINITY, 2.0], [0.0, 1.0, f64::NAN], [1.0, 1.0, 1.0]] {
            assert!(strip_chart_svg("t", &times, &channel).is_err(), "{times:?}");
        }
        assert_eq!(padded_range(&[0.0, 0.0, -0.0]), (-1.0, 1.0));
        assert_eq!(padded_range(&[250.0, 250.0]), (225.0, 275.0));
        assert_eq!(
            (axis_label(-0.0001, 2.0), axis_label(0.5, 2.0), axis_label(1234.5, 3000.0)),
            ("0.00".into(), "0.50".into(), "1234".into())
        );
    }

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

    #[test]
    fn a_png_has_the_chart_size_and_its_traces_in_every_strip() {
        let time: Vec<f64> = (0..50).map(f64::from).collect();
        let a: Vec<f64> = time.iter().map(|t| t.sin()).collect();
        let channels = [Channel { name: "pitch", unit: "deg", samples: &a }; 3];
        let bytes = strip_chart_png("test run", &time, &channels).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!((info.width, info.height), chart_size(3));
        let row = info.width as usize * 3;
        for strip in 0..3 {
            let rows = 40 + strip * 130..40 + (strip + 1) * 130;
            let blue = rows
                .flat_map(|y| {
                    rgb[y * row..(y + 1) * row].chunks(3).map(|p| (p[0], p[1], p[2])).collect::<Vec<_>>()
                })
                .filter(|&(r, g, b)| b > 200 && r < 80 && g < 80)
                .count();
            assert!(blue > 100, "strip {strip}: {blue} blue pixels of its trace");
        }
        let dark_title = rgb[..40 * row].chunks(3).filter(|p| p[0] < 100 && p[1] < 100 && p[2] < 100).count();
        assert!(dark_title > 50, "the title is drawn in text: {dark_title} dark pixels");
    }
}
