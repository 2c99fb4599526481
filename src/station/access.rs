//! Who may use the station: the request's `Host` (a name that is not the station's own is a
//! DNS-rebinding page on the trainee's browser: refused), the token (compared in constant time),
//! the request's `Origin` (a page served from elsewhere must not drive the rig through a
//! trainee's browser), and the rate of commands (a stuck button or a script in a loop must not
//! flood the command box).

use std::time::Instant;

use axum::http::HeaderMap;
use axum::http::header::{AUTHORIZATION, HOST, ORIGIN};

/// Commands a second the station takes, on average.
pub const COMMANDS_PER_S: f64 = 20.0;

/// Commands it takes in a burst.
pub const COMMAND_BURST: f64 = 40.0;

/// Why a request is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// A `Host` the station does not answer to (missing, another port, a foreign name).
    Host,
    /// No token, or the wrong one.
    Token,
    /// An `Origin` that is not the station's own.
    Origin,
    /// Too many commands.
    Rate,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Refusal::Host => {
                "the request names a host this station does not answer to (hint: use its address, e.g. http://127.0.0.1:8080/, or let a name through with --station-host NAME)"
            }
            Refusal::Token => {
                "a station token is required (hint: Authorization: Bearer TOKEN, or ?token=TOKEN)"
            }
            Refusal::Origin => "the request comes from a page the station did not serve",
            Refusal::Rate => "too many commands from this client (hint: at most 20 a second)",
        })
    }
}

/// A fresh token: 128 bits from the operating system, as 32 hex digits.
pub fn new_token() -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut bytes)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Reads a token from a file: its first line, trimmed; an empty one is an error.
pub fn token_from_file(path: &std::path::Path) -> std::io::Result<String> {
    let text = std::fs::read_to_string(path)?;
    let token = text.lines().next().unwrap_or("").trim().to_owned();
    if token.is_empty() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "the token file's first line is empty",
        ));
    }
    Ok(token)
}

/// Equal strings, in a time that does not depend on where they differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The request carries `token` (or none is needed), in its header or its `token` query value.
pub fn check_token(
    expected: Option<&str>,
    headers: &HeaderMap,
    query_token: Option<&str>,
) -> Result<(), Refusal> {
    let Some(expected) = expected else { return Ok(()) };
    let bearer =
        headers.get(AUTHORIZATION).and_then(|v| v.to_str().ok()).and_then(|v| v.strip_prefix("Bearer "));
    match bearer.or(query_token) {
        Some(given) if same(given, expected) => Ok(()),
        _ => Err(Refusal::Token),
    }
}

/// The request's `Host` names the station: its port, and an address it is bound to (any IP
/// literal when bound to every interface; `localhost` when bound to loopback or every
/// interface), or one of the names it was given (`--station-host`). An IP literal cannot be
/// rebound by DNS, so a page from a foreign name never passes.
pub fn check_host(headers: &HeaderMap, bound: std::net::SocketAddr, names: &[String]) -> Result<(), Refusal> {
    let host = headers.get(HOST).and_then(|h| h.to_str().ok()).ok_or(Refusal::Host)?;
    let (name, port) = split_host(host).ok_or(Refusal::Host)?;
    if port.unwrap_or(80) != bound.port() {
        return Err(Refusal::Host);
    }
    let every = bound.ip().is_unspecified();
    let allowed = match name.parse::<std::net::IpAddr>() {
        Ok(ip) => every || ip == bound.ip(),
        Err(_) if name.eq_ignore_ascii_case("localhost") => every || bound.ip().is_loopback(),
        Err(_) => names.iter().any(|n| n.eq_ignore_ascii_case(name)),
    };
    if allowed { Ok(()) } else { Err(Refusal::Host) }
}

/// `name[:port]` or `[v6][:port]` into the name (brackets off) and the port.
fn split_host(host: &str) -> Option<(&str, Option<u16>)> {
    let (name, port) = match host.strip_prefix('[') {
        Some(rest) => {
            let (name, after) = rest.split_once(']')?;
            (name, after.strip_prefix(':'))
        }
        None => match host.rsplit_once(':') {
            Some((name, port)) => (name, Some(port)),
            None => (host, None),
        },
    };
    let port = port.map(str::parse).transpose().ok()?;
    (!name.is_empty()).then_some((name, port))
}

/// A request without an `Origin` (a script) or with the station's own (`http://HOST`) passes.
pub fn check_origin(headers: &HeaderMap) -> Result<(), Refusal> {
    let Some(origin) = headers.get(ORIGIN) else { return Ok(()) };
    let host = headers.get(HOST).and_then(|h| h.to_str().ok()).unwrap_or("");
    match origin.to_str() {
        Ok(origin) if !host.is_empty() && origin == format!("http://{host}") => Ok(()),
        _ => Err(Refusal::Origin),
    }
}

/// A token bucket: [`COMMAND_BURST`] at once, refilled at [`COMMANDS_PER_S`].
#[derive(Debug)]
pub struct RateLimit {
    tokens: f64,
    last: Instant,
}

impl Default for RateLimit {
    fn default() -> Self {
        RateLimit { tokens: COMMAND_BURST, last: Instant::now() }
    }
}

impl RateLimit {
    /// When it last took or refused a command.
    pub fn last_used(&self) -> Instant {
        self.last
    }

    /// Takes one command's token at `now`, or refuses.
    pub fn take(&mut self, now: Instant) -> Result<(), Refusal> {
        let elapsed = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + elapsed * COMMANDS_PER_S).min(COMMAND_BURST);
        if self.tokens < 1.0 {
            return Err(Refusal::Rate);
        }
        self.tokens -= 1.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use axum::http::HeaderValue;

    use super::*;

    #[test]
    fn a_token_is_taken_from_the_header_or_the_query_and_must_match() {
        let mut headers = HeaderMap::new();
        assert_eq!(check_token(None, &headers, None), Ok(()));
        assert_eq!(check_token(Some("abc"), &headers, None), Err(Refusal::Token));
        assert_eq!(check_token(Some("abc"), &headers, Some("abc")), Ok(()));
        assert_eq!(check_token(Some("abc"), &headers, Some("abd")), Err(Refusal::Token));
        headers.insert(AUTHORIZATION, HeaderValue::from_static("Bearer abc"));
        assert_eq!(check_token(Some("abc"), &headers, None), Ok(()));
        assert_eq!(check_token(Some("abcd"), &headers, None), Err(Refusal::Token));
    }

    #[test]
    fn only_a_host_the_station_answers_to_passes() {
        let host = |value: &'static str| {
            let mut headers = HeaderMap::new();
            headers.insert(HOST, HeaderValue::from_static(value));
            headers
        };
        let loopback: std::net::SocketAddr = "127.0.0.1:8080".parse().unwrap();
        let every: std::net::SocketAddr = "0.0.0.0:8080".parse().unwrap();
        let names = ["bridge.local".to_owned()];
        assert_eq!(check_host(&host("127.0.0.1:8080"), loopback, &[]), Ok(()));
        assert_eq!(check_host(&host("localhost:8080"), loopback, &[]), Ok(()));
        assert_eq!(
            check_host(&host("evil.example:8080"), loopback, &[]),
            Err(Refusal::Host),
            "a rebound name"
        );
        assert_eq!(check_host(&host("127.0.0.1:9090"), loopback, &[]), Err(Refusal::Host), "another port");
        assert_eq!(check_host(&host("10.1.2.3:8080"), loopback, &[]), Err(Refusal::Host));
        assert_eq!(check_host(&host("10.1.2.3:8080"), every, &[]), Ok(()), "any address of an open station");
        assert_eq!(check_host(&host("[::1]:8080"), every, &[]), Ok(()));
        assert_eq!(check_host(&host("Bridge.Local:8080"), every, &names), Ok(()), "a name it was given");
        assert_eq!(check_host(&host("evil.example:8080"), every, &names), Err(Refusal::Host));
        assert_eq!(check_host(&HeaderMap::new(), loopback, &[]), Err(Refusal::Host), "HTTP/1.1 sends a Host");
        let port_80: std::net::SocketAddr = "127.0.0.1:80".parse().unwrap();
        assert_eq!(check_host(&host("127.0.0.1"), port_80, &[]), Ok(()));
    }

    #[test]
    fn only_the_stations_own_origin_passes() {
        let mut headers = HeaderMap::new();
        headers.insert(HOST, HeaderValue::from_static("127.0.0.1:8080"));
        assert_eq!(check_origin(&headers), Ok(()), "a script sends no origin");
        headers.insert(ORIGIN, HeaderValue::from_static("http://127.0.0.1:8080"));
        assert_eq!(check_origin(&headers), Ok(()));
        headers.insert(ORIGIN, HeaderValue::from_static("http://evil.example"));
        assert_eq!(check_origin(&headers), Err(Refusal::Origin));
    }

    #[test]
    fn commands_beyond_the_burst_wait_for_the_rate() {
        let start = Instant::now();
        let mut limit = RateLimit { tokens: COMMAND_BURST, last: start };
        assert!((0..40).all(|_| limit.take(start).is_ok()));
        assert_eq!(limit.take(start), Err(Refusal::Rate));
        assert_eq!(limit.take(start + Duration::from_millis(50)), Ok(()), "one more after 1/20 s");
    }

    #[test]
    fn a_fresh_token_is_128_bits_of_hex() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 32);
        assert!(a.chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
