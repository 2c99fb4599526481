//! The station's accept loop: how many connections it holds and for how long, so that idle or
//! half-sent requests cannot use up the process's file descriptors and lock the instructor out.
//!
//! - each request head must arrive within [`HEADER_READ_TIMEOUT`] (hyper's header timer; an
//!   idle keep-alive connection waits no longer for its next request);
//! - at most [`MAX_CONNECTIONS`] at once, and [`MAX_CONNECTIONS_PER_CLIENT`] from one address;
//!   when full, the oldest connection that has never completed a request is closed to make
//!   room (the instructor's page, which has, keeps its own);
//! - every request carries its connection's [`Peer`] (the client's address and the
//!   connection's number), by which commands are rate-limited per client.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::sync::oneshot;
use tokio::task::AbortHandle;

/// How long a request head may take to arrive, and an idle connection may wait for its next.
pub const HEADER_READ_TIMEOUT: Duration = Duration::from_secs(5);

/// Connections held at once.
pub const MAX_CONNECTIONS: usize = 256;

/// Connections held at once from one client address.
pub const MAX_CONNECTIONS_PER_CLIENT: usize = 32;

/// The connection a request came on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Peer {
    /// The client's address.
    pub address: SocketAddr,
    /// The connection's number (from 1, in the order accepted).
    pub connection: u64,
}

/// A connection held.
#[derive(Debug)]
struct Held {
    client: IpAddr,
    since: Instant,
    served: Arc<AtomicBool>,
    abort: AbortHandle,
}

/// The connections held, by number.
#[derive(Debug, Default)]
pub struct Connections {
    held: HashMap<u64, Held>,
    next: u64,
    refused: u64,
    evicted: u64,
}

/// What became of a connection accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admission {
    /// Held, with this number.
    Held(u64),
    /// Refused: its client holds its share already, or every connection has served a request.
    Refused,
}

impl Connections {
    /// Admits a connection from `client` at `now`, closing the oldest that has never completed
    /// a request when the station is full; `abort` closes the new one later.
    fn admit(
        &mut self,
        client: IpAddr,
        now: Instant,
        served: Arc<AtomicBool>,
        abort: AbortHandle,
    ) -> Admission {
        let from_client = self.held.values().filter(|h| h.client == client).count();
        if from_client >= MAX_CONNECTIONS_PER_CLIENT && !self.evict(|h| h.client == client) {
            self.refused += 1;
            return Admission::Refused;
        }
        if self.held.len() >= MAX_CONNECTIONS && !self.evict(|_| true) {
            self.refused += 1;
            return Admission::Refused;
        }
        self.next += 1;
        self.held.insert(self.next, Held { client, since: now, served, abort });
        Admission::Held(self.next)
    }

    /// Closes the oldest connection among `which` that has never completed a request.
    fn evict(&mut self, which: impl Fn(&Held) -> bool) -> bool {
        let oldest = self
            .held
            .iter()
            .filter(|(_, h)| which(h) && !h.served.load(Ordering::Relaxed))
            .min_by_key(|(_, h)| h.since)
            .map(|(id, _)| *id);
        let Some(id) = oldest else { return false };
        if let Some(held) = self.held.remove(&id) {
            held.abort.abort();
            self.evicted += 1;
        }
        true
    }

    fn release(&mut self, id: u64) {
        self.held.remove(&id);
    }

    /// Connections held now, refused and closed to make room, since start.
    pub fn counts(&self) -> (usize, u64, u64) {
        (self.held.len(), self.refused, self.evicted)
    }
}

/// Serves `router` on `listener` until `stopped` fires; `connections` keeps the count.
pub async fn serve(
    listener: tokio::net::TcpListener,
    router: Router,
    connections: Arc<Mutex<Connections>>,
    mut stopped: oneshot::Receiver<()>,
) {
    let mut tasks = tokio::task::JoinSet::new();
    loop {
        let accepted = tokio::select! {
            _ = &mut stopped => break,
            accepted = listener.accept() => accepted,
            Some(_) = tasks.join_next(), if !tasks.is_empty() => continue,
        };
        let (stream, address) = match accepted {
            Ok(accepted) => accepted,
            Err(error) => {
                tracing::warn!(%error, "the station could not accept a connection");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let served = Arc::new(AtomicBool::new(false));
        let (admitted, admission) = oneshot::channel();
        let connection = connect(
            stream,
            address,
            router.clone(),
            Arc::clone(&served),
            admission,
            Arc::clone(&connections),
        );
        let abort = tasks.spawn(connection);
        let verdict = connections.lock().map_or(Admission::Refused, |mut held| {
            held.admit(address.ip(), Instant::now(), served, abort.clone())
        });
        if verdict == Admission::Refused {
            abort.abort();
        }
        let _ = admitted.send(verdict);
    }
    tasks.abort_all();
}

/// One connection: HTTP/1.1 with upgrades (the live WebSocket), its heads timed, each request
/// stamped with its [`Peer`], the connection marked as having served once one completes.
async fn connect(
    stream: tokio::net::TcpStream,
    address: SocketAddr,
    router: Router,
    served: Arc<AtomicBool>,
    admission: oneshot::Receiver<Admission>,
    connections: Arc<Mutex<Connections>>,
) {
    let Ok(Admission::Held(id)) = admission.await else { return };
    let peer = Peer { address, connection: id };
    let service = hyper::service::service_fn(move |mut request: hyper::Request<hyper::body::Incoming>| {
        request.extensions_mut().insert(peer);
        let (router, served) = (router.clone(), Arc::clone(&served));
        async move {
            let response = tower::ServiceExt::oneshot(router, request).await;
            served.store(true, Ordering::Relaxed);
            response
        }
    });
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder.timer(TokioTimer::new()).header_read_timeout(HEADER_READ_TIMEOUT);
    let connection = builder.serve_connection(TokioIo::new(stream), service).with_upgrades();
    if let Err(error) = connection.await {
        tracing::debug!(%error, %address, "a station connection ended");
    }
    if let Ok(mut held) = connections.lock() {
        held.release(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    async fn idle_task(set: &mut tokio::task::JoinSet<()>) -> AbortHandle {
        set.spawn(std::future::pending())
    }

    #[tokio::test]
    async fn a_full_station_closes_the_oldest_connection_that_never_served_and_keeps_the_others() {
        let mut set = tokio::task::JoinSet::new();
        let mut held = Connections::default();
        let (a, b): (IpAddr, IpAddr) = ("10.0.0.1".parse().unwrap(), "10.0.0.2".parse().unwrap());
        let start = Instant::now();
        let mut flags = Vec::new();
        for i in 0..MAX_CONNECTIONS_PER_CLIENT {
            let served = Arc::new(AtomicBool::new(i == 0));
            flags.push(Arc::clone(&served));
            let when = start + Duration::from_millis(i as u64);
            assert!(matches!(held.admit(a, when, served, idle_task(&mut set).await), Admission::Held(_)));
        }
        let first_idle = held
            .held
            .iter()
            .filter(|(_, h)| !h.served.load(Ordering::Relaxed))
            .min_by_key(|(_, h)| h.since)
            .map(|(id, _)| *id);
        let next = held.admit(a, start + Duration::from_secs(1), Arc::default(), idle_task(&mut set).await);
        assert!(matches!(next, Admission::Held(_)), "its client's oldest idle one made room");
        assert!(!held.held.contains_key(&first_idle.unwrap()));
        assert!(held.held.values().any(|h| h.served.load(Ordering::Relaxed)), "the one that served is kept");
        assert_eq!(held.counts(), (MAX_CONNECTIONS_PER_CLIENT, 0, 1));
        flags.iter().for_each(|f| f.store(true, Ordering::Relaxed));
        for h in held.held.values() {
            h.served.store(true, Ordering::Relaxed);
        }
        let refused =
            held.admit(a, start + Duration::from_secs(2), Arc::default(), idle_task(&mut set).await);
        assert_eq!(refused, Admission::Refused, "every one of its connections serves: the new one waits");
        let other = held.admit(b, start + Duration::from_secs(2), Arc::default(), idle_task(&mut set).await);
        assert!(matches!(other, Admission::Held(_)), "another client has its own share");
        set.abort_all();
    }
}
