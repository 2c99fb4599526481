//! A transport that reopens itself: when its interface vanishes (or is bus-off and the error
//! persists) it is dropped and reopened with exponential backoff, 100 ms doubling to 5 s, while
//! the bridge sees `Down` errors and faults as it should. Reading resumes on the new socket.

use std::time::{Duration, Instant};

use super::{
    AnyTransport, BusError, BusErrorKind, CanTransport, Health, Received, SendOutcome, TransportSpec,
};
use crate::frame::Frame;

const FIRST_BACKOFF: Duration = Duration::from_millis(100);
const MAX_BACKOFF: Duration = Duration::from_secs(5);

/// A transport by name that reopens after it vanishes.
#[derive(Debug)]
pub struct Reconnecting {
    spec: TransportSpec,
    inner: Option<AnyTransport>,
    retry_at: Instant,
    backoff: Duration,
    reopened: u64,
    last_health: Health,
}

impl Reconnecting {
    /// Wraps an open transport.
    pub fn new(spec: TransportSpec, inner: AnyTransport) -> Reconnecting {
        Reconnecting {
            spec,
            inner: Some(inner),
            retry_at: Instant::now(),
            backoff: FIRST_BACKOFF,
            reopened: 0,
            last_health: Health::default(),
        }
    }

    /// How many times it was reopened.
    pub fn reopened(&self) -> u64 {
        self.reopened
    }

    /// The transport's name.
    pub fn spec(&self) -> &TransportSpec {
        &self.spec
    }

    fn live(&mut self) -> Result<&mut AnyTransport, BusError> {
        if self.inner.is_none() && Instant::now() >= self.retry_at {
            match AnyTransport::open(&self.spec) {
                Ok(transport) => {
                    self.inner = Some(transport);
                    self.backoff = FIRST_BACKOFF;
                    self.reopened += 1;
                }
                Err(_) => {
                    self.retry_at = Instant::now() + self.backoff;
                    self.backoff = (self.backoff * 2).min(MAX_BACKOFF);
                }
            }
        }
        self.inner.as_mut().ok_or(BusError::of(BusErrorKind::Down))
    }

    fn on_error(&mut self, error: BusError) -> BusError {
        if error.kind == BusErrorKind::Gone {
            if let Some(inner) = &self.inner {
                self.last_health = inner.health();
            }
            self.inner = None;
            self.retry_at = Instant::now() + self.backoff;
        }
        error
    }
}

impl CanTransport for Reconnecting {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        let result = self.live()?.try_recv();
        result.map_err(|e| self.on_error(e))
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        let result = self.live()?.try_send(frame);
        result.map_err(|e| self.on_error(e))
    }

    fn health(&self) -> Health {
        match &self.inner {
            Some(inner) => inner.health(),
            None => Health { state: super::BusState::Down, ..self.last_health },
        }
    }
}
