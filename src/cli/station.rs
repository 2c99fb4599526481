//! `--station ADDR:PORT` on `run` and `demo`: the instructor's station served from the bridge
//! process ([`hilbridge::station`]), its token read from a file or made and printed.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{Context, Result};

use hilbridge::profile::ChannelMap;
use hilbridge::rig::RigLink;
use hilbridge::station::{Station, StationConfig, access};

/// The station's options.
#[derive(Debug, Clone, clap::Args)]
pub(super) struct StationArgs {
    /// Serve the instructor's station on ADDR:PORT, or on PORT of 127.0.0.1 (any other address
    /// than loopback needs a token).
    #[arg(long, value_name = "ADDR:PORT", value_parser = station_address)]
    pub station: Option<SocketAddr>,
    /// The station's token, the first line of this file (default: made at start and printed;
    /// bound to loopback, no token unless this is given).
    #[arg(long, value_name = "FILE", requires = "station")]
    pub station_token_file: Option<PathBuf>,
    /// Where the station's recordings go, a folder each.
    #[arg(long, value_name = "DIR", default_value = "recordings", requires = "station")]
    pub station_recordings: PathBuf,
    /// The folder of lesson plans the station offers (its `*.toml` files; the shipped ones by
    /// default).
    #[arg(long, value_name = "DIR", default_value = "hw-profiles/lessons", requires = "station")]
    pub station_lessons: PathBuf,
    /// A host name the station answers to besides its addresses (repeatable): requests naming
    /// any other are refused, which keeps a DNS-rebinding page out.
    #[arg(long = "station-host", value_name = "NAME", requires = "station")]
    pub station_hosts: Vec<String>,
}

/// `ADDR:PORT`, or a bare `PORT` on the loopback address.
fn station_address(text: &str) -> Result<SocketAddr, String> {
    match text.parse::<u16>() {
        Ok(port) => Ok(SocketAddr::from(([127, 0, 0, 1], port))),
        Err(_) => text
            .parse()
            .map_err(|_| format!("'{text}' is not ADDR:PORT or PORT (hint: 127.0.0.1:8080, or 8080)")),
    }
}

impl StationArgs {
    /// Starts the station on `link` if `--station` asks for one, and prints where it is.
    pub fn start(
        &self,
        link: RigLink,
        map: &ChannelMap,
        gateway: Option<&hilbridge::attach::dis_gateway::Gateway>,
        image_generator: Option<&hilbridge::attach::cigi_host::CigiHost>,
    ) -> Result<Option<Station>> {
        let Some(bind) = self.station else { return Ok(None) };
        let token = match &self.station_token_file {
            Some(file) => Some(
                access::token_from_file(file)
                    .with_context(|| format!("cannot read the station token from {}", file.display()))?,
            ),
            None if bind.ip().is_loopback() => None,
            None => Some(access::new_token().context("cannot make a station token")?),
        };
        let config = StationConfig {
            bind,
            token: token.clone(),
            hosts: self.station_hosts.clone(),
            recordings: self.station_recordings.clone(),
            lessons: self.station_lessons.clone(),
            exercise: gateway.map(hilbridge::attach::dis_gateway::Gateway::board),
            image_generator: image_generator.map(hilbridge::attach::cigi_host::CigiHost::board),
        };
        let station = Station::start(link, map, config)?;
        let address = station.address();
        match token {
            Some(token) => eprintln!("instructor station: http://{address}/?token={token}"),
            None => eprintln!("instructor station: http://{address}/"),
        }
        Ok(Some(station))
    }
}
