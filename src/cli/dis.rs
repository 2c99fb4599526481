//! `--dis [ADDR:PORT]` on `run` and `demo`: the vehicle joins a DIS exercise
//! ([`hilbridge::dis`]), its ids from the channel map's `[dis]` section or these flags, and says
//! on stop what it sent and heard.

use std::net::SocketAddr;
use std::path::Path;

use anyhow::Result;

use hilbridge::attach::dis_gateway::{Gateway, GatewayConfig, GatewayStats, default_listen};
use hilbridge::dis::ExerciseSettings;
use hilbridge::dis::pdu::EntityKey;
use hilbridge::profile::ChannelMap;
use hilbridge::rig::RigLink;

/// Where DIS goes when `--dis` names no address: this machine only.
const DEFAULT_TARGET: &str = "127.0.0.1:3000";

/// The exercise options.
#[derive(Debug, Clone, clap::Args)]
pub(super) struct DisArgs {
    /// Join a DIS exercise: Entity State PDUs to ADDR:PORT (bare --dis: 127.0.0.1:3000; a
    /// broadcast or multicast address is sent to only when given here).
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = DEFAULT_TARGET, value_parser = address)]
    pub dis: Option<SocketAddr>,
    /// Listen for the exercise's PDUs on ADDR:PORT (default: for a loopback target the next port
    /// up, 127.0.0.1:3001; the group for a multicast one; else the target's port on every address).
    #[arg(long, value_name = "ADDR:PORT", requires = "dis", value_parser = address)]
    pub dis_listen: Option<SocketAddr>,
    /// The exercise id, 1..255 (default: the profile's dis.exercise_id, else 1).
    #[arg(long, value_name = "N", requires = "dis", value_parser = clap::value_parser!(u8).range(1..))]
    pub dis_exercise: Option<u8>,
    /// The vehicle's SITE:APPLICATION:ENTITY ids (default: the profile's, else 1:1:1).
    #[arg(long, value_name = "SITE:APP:ENTITY", requires = "dis", value_parser = entity_key)]
    pub dis_entity: Option<EntityKey>,
}

/// `ADDR:PORT`, or a bare `PORT` on loopback.
pub(super) fn address(text: &str) -> Result<SocketAddr, String> {
    match text.parse::<u16>() {
        Ok(port) => Ok(SocketAddr::from(([127, 0, 0, 1], port))),
        Err(_) => {
            text.parse().map_err(|_| format!("'{text}' is not ADDR:PORT or PORT (hint: {DEFAULT_TARGET})"))
        }
    }
}

/// `SITE:APPLICATION:ENTITY`, each 1..65534.
fn entity_key(text: &str) -> Result<EntityKey, String> {
    let bad = || format!("'{text}' is not SITE:APPLICATION:ENTITY with each 1..65534 (hint: 1:1:1)");
    let ids: Vec<u16> =
        text.split(':').map(|p| p.parse::<u16>().map_err(|_| bad())).collect::<Result<_, _>>()?;
    match ids[..] {
        [site, application, entity] if ids.iter().all(|id| (1..=65534).contains(id)) => {
            Ok(EntityKey { site, application, entity })
        }
        _ => Err(bad()),
    }
}

impl DisArgs {
    /// Joins the exercise if `--dis` asks to, and says where; the vehicle profile at `vehicle`
    /// names it when the map gives no marking.
    pub fn start(&self, link: RigLink, map: &ChannelMap, vehicle: &Path) -> Result<Option<Gateway>> {
        let Some(target) = self.dis else { return Ok(None) };
        let mut profile = map.dis.clone().unwrap_or_default();
        profile.exercise = self.dis_exercise.unwrap_or(profile.exercise);
        profile.key = self.dis_entity.unwrap_or(profile.key);
        let name = vehicle.file_stem().map_or_else(|| "vehicle".into(), |s| s.to_string_lossy());
        let settings = ExerciseSettings::new(&profile, link.info().vehicle_kind, &name);
        let listen = self.dis_listen.unwrap_or_else(|| default_listen(target));
        let identity = settings.identity.clone();
        let gateway = Gateway::start(link, GatewayConfig { settings, target, listen })?;
        eprintln!(
            "dis: exercise {} entity {} ({}, {}) to {target}, listening on {}",
            identity.exercise,
            identity.key,
            identity.marking,
            identity.entity_type,
            gateway.listening()
        );
        Ok(Some(gateway))
    }
}

/// Leaves the exercise (the last PDU marks the vehicle deactivated) and says what it did.
pub(super) fn stop(gateway: Option<Gateway>) {
    if let Some(gateway) = gateway {
        report(&gateway.stop());
    }
}

fn report(s: &GatewayStats) {
    let [first, heartbeat, position, orientation, appearance] = s.sent_by_reason;
    eprintln!(
        "dis: sent {} PDUs (first {first}, heartbeat {heartbeat}, position {position}, orientation {orientation}, appearance {appearance}), send errors {}; received {} datagrams, {} entity reports, {} ignored, {} not DIS, {} expired",
        s.sent, s.send_errors, s.datagrams, s.reports, s.ignored, s.malformed, s.expired
    );
    if let Some(error) = &s.last_send_error {
        eprintln!("dis: last send error: {error}");
    }
}
