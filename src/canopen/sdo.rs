//! The SDO client (CiA 301 7.2.4), sans-I/O: expedited and segmented upload (read) and download
//! (write) of one object, every response checked (its command, its object, the toggle bit, the
//! size the server indicated), and the abort codes with their CiA 301 meanings. The caller
//! sends each request on 0x600 + node, feeds back each response from 0x580 + node, and on its
//! own timeout sends [`SdoClient::timed_out`]'s abort.

use std::fmt;

/// The largest object a segmented upload takes (a technician's tool, not a firmware download).
pub const MAX_TRANSFER_BYTES: usize = 1 << 20;

/// The SDO request identifier base: client to server on 0x600 + node.
pub const REQUEST_BASE: u16 = 0x600;
/// The SDO response identifier base: server to client on 0x580 + node.
pub const RESPONSE_BASE: u16 = 0x580;

/// An object of a dictionary: index and subindex.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Address {
    /// The index, 0x0000..=0xFFFF.
    pub index: u16,
    /// The subindex.
    pub subindex: u8,
}

impl Address {
    fn of(payload: &[u8; 8]) -> Address {
        Address { index: u16::from_le_bytes([payload[1], payload[2]]), subindex: payload[3] }
    }

    fn multiplexer(self) -> [u8; 3] {
        let [low, high] = self.index.to_le_bytes();
        [low, high, self.subindex]
    }
}

impl fmt::Display for Address {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:04X}:{:02X}", self.index, self.subindex)
    }
}

/// CiA 301's SDO abort codes and their meanings (table 22).
const ABORT_CODES: [(u32, &str); 31] = [
    (0x0503_0000, "toggle bit not alternated"),
    (0x0504_0000, "SDO protocol timed out"),
    (0x0504_0001, "client/server command specifier not valid or unknown"),
    (0x0504_0002, "invalid block size"),
    (0x0504_0003, "invalid sequence number"),
    (0x0504_0004, "CRC error"),
    (0x0504_0005, "out of memory"),
    (0x0601_0000, "unsupported access to an object"),
    (0x0601_0001, "attempt to read a write only object"),
    (0x0601_0002, "attempt to write a read only object"),
    (0x0602_0000, "object does not exist in the object dictionary"),
    (0x0604_0041, "object cannot be mapped to the PDO"),
    (0x0604_0042, "the number and length of the objects to be mapped would exceed the PDO length"),
    (0x0604_0043, "general parameter incompatibility"),
    (0x0604_0047, "general internal incompatibility in the device"),
    (0x0606_0000, "access failed due to a hardware error"),
    (0x0607_0010, "data type does not match, length of service parameter does not match"),
    (0x0607_0012, "data type does not match, length of service parameter too high"),
    (0x0607_0013, "data type does not match, length of service parameter too low"),
    (0x0609_0011, "sub-index does not exist"),
    (0x0609_0030, "invalid value for parameter"),
    (0x0609_0031, "value of parameter written too high"),
    (0x0609_0032, "value of parameter written too low"),
    (0x0609_0036, "maximum value is less than minimum value"),
    (0x060A_0023, "resource not available: SDO connection"),
    (0x0800_0000, "general error"),
    (0x0800_0020, "data cannot be transferred or stored to the application"),
    (0x0800_0021, "data cannot be transferred or stored to the application because of local control"),
    (
        0x0800_0022,
        "data cannot be transferred or stored to the application because of the present device state",
    ),
    (0x0800_0023, "object dictionary dynamic generation failed or no object dictionary is present"),
    (0x0800_0024, "no data available"),
];

/// An SDO abort code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AbortCode(pub u32);

impl AbortCode {
    /// The SDO protocol timed out.
    pub const TIMED_OUT: AbortCode = AbortCode(0x0504_0000);
    /// The command specifier is not valid or unknown.
    pub const BAD_COMMAND: AbortCode = AbortCode(0x0504_0001);
    /// The toggle bit did not alternate.
    pub const TOGGLE: AbortCode = AbortCode(0x0503_0000);
    /// Out of memory (an upload larger than [`MAX_TRANSFER_BYTES`]).
    pub const OUT_OF_MEMORY: AbortCode = AbortCode(0x0504_0005);
    /// The length does not match.
    pub const LENGTH: AbortCode = AbortCode(0x0607_0010);
    /// A general error.
    pub const GENERAL: AbortCode = AbortCode(0x0800_0000);

    /// CiA 301's meaning of the code, `None` for a code it does not define.
    pub fn meaning(self) -> Option<&'static str> {
        ABORT_CODES.iter().find(|(code, _)| *code == self.0).map(|(_, meaning)| *meaning)
    }
}

impl fmt::Display for AbortCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.meaning() {
            Some(meaning) => write!(f, "{:08X} ({meaning})", self.0),
            None => write!(f, "{:08X} (not a CiA 301 code; manufacturer specific?)", self.0),
        }
    }
}

/// Why a transfer failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SdoError {
    /// The server aborted it.
    Aborted(AbortCode),
    /// The server's answer broke the protocol; the client aborted with this code.
    Protocol {
        /// What was wrong.
        reason: String,
        /// The code the client's abort carried.
        code: AbortCode,
    },
    /// No answer came in time; the client aborted.
    TimedOut,
}

impl fmt::Display for SdoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SdoError::Aborted(code) => write!(f, "aborted by the node: {code}"),
            SdoError::Protocol { reason, code } => write!(f, "{reason}; aborted with {code}"),
            SdoError::TimedOut => {
                write!(f, "no answer (hint: is the node on the bus and in pre-operational or operational?)")
            }
        }
    }
}

impl std::error::Error for SdoError {}

/// What the client wants next.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SdoStep {
    /// Send this request, then feed the response back.
    Send([u8; 8]),
    /// The upload finished with these bytes.
    Uploaded(Vec<u8>),
    /// The download finished.
    Downloaded,
    /// The transfer failed; send the abort frame when there is one (the client aborts a
    /// server that broke the protocol; a server's own abort needs no answer).
    Failed(SdoError, Option<[u8; 8]>),
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum State {
    UploadInitiate,
    UploadSegments { toggle: bool, size: Option<usize>, data: Vec<u8> },
    DownloadInitiate { expedited: bool },
    DownloadSegments { toggle: bool, sent: usize },
    Done,
}

/// One transfer of one object with one node's SDO server.
#[derive(Clone, Debug)]
pub struct SdoClient {
    address: Address,
    state: State,
    data: Vec<u8>,
}

impl SdoClient {
    /// Starts reading `address`; returns the client and its first request.
    pub fn upload(address: Address) -> (SdoClient, [u8; 8]) {
        let request = request(0x40, address, [0; 4]);
        (SdoClient { address, state: State::UploadInitiate, data: Vec::new() }, request)
    }

    /// Starts writing `data` to `address` (expedited up to 4 bytes, else segmented); returns
    /// the client and its first request.
    pub fn download(address: Address, data: Vec<u8>) -> (SdoClient, [u8; 8]) {
        let (command, body) = match data.len() {
            1..=4 => {
                let mut body = [0; 4];
                body[..data.len()].copy_from_slice(&data);
                (0x23 | (((4 - data.len()) as u8) << 2), body)
            }
            n => (0x21, (n as u32).to_le_bytes()),
        };
        let expedited = (1..=4).contains(&data.len());
        let client = SdoClient { address, state: State::DownloadInitiate { expedited }, data };
        (client, request(command, address, body))
    }

    /// The object being transferred.
    pub fn address(&self) -> Address {
        self.address
    }

    /// The abort to send when the caller's timeout ends the transfer.
    pub fn timed_out(&mut self) -> [u8; 8] {
        self.state = State::Done;
        abort(self.address, AbortCode::TIMED_OUT)
    }

    /// Feeds one response payload (from 0x580 + node) to the client.
    pub fn on_response(&mut self, payload: &[u8]) -> SdoStep {
        let Ok(payload) = <&[u8; 8]>::try_from(payload) else {
            return self
                .protocol(format!("a response of {} bytes, not 8", payload.len()), AbortCode::GENERAL);
        };
        if payload[0] >> 5 == 4 {
            let of = Address::of(payload);
            if of != self.address {
                let reason = format!("the node aborted {of}, not the object asked for ({})", self.address);
                return self.protocol(reason, AbortCode::GENERAL);
            }
            self.state = State::Done;
            return SdoStep::Failed(SdoError::Aborted(AbortCode(abort_code(payload))), None);
        }
        match std::mem::replace(&mut self.state, State::Done) {
            State::UploadInitiate => self.upload_initiated(payload),
            State::UploadSegments { toggle, size, data } => self.upload_segment(payload, toggle, size, data),
            State::DownloadInitiate { expedited } => self.download_initiated(payload, expedited),
            State::DownloadSegments { toggle, sent } => {
                self.download_segment_acknowledged(payload, toggle, sent)
            }
            State::Done => {
                self.protocol("a response after the transfer ended".into(), AbortCode::BAD_COMMAND)
            }
        }
    }

    fn upload_initiated(&mut self, payload: &[u8; 8]) -> SdoStep {
        if let Some(failed) = self.check_initiate(payload, 2, "upload") {
            return failed;
        }
        let (expedited, sized) = (payload[0] & 0x02 != 0, payload[0] & 0x01 != 0);
        if expedited {
            let len = if sized { 4 - usize::from((payload[0] >> 2) & 0x03) } else { 4 };
            return SdoStep::Uploaded(payload[4..4 + len].to_vec());
        }
        let size =
            sized.then(|| u32::from_le_bytes([payload[4], payload[5], payload[6], payload[7]]) as usize);
        if size.is_some_and(|size| size > MAX_TRANSFER_BYTES) {
            let reason =
                format!("the node offers {} bytes, more than {MAX_TRANSFER_BYTES}", size.unwrap_or(0));
            return self.protocol(reason, AbortCode::OUT_OF_MEMORY);
        }
        let data = Vec::with_capacity(size.unwrap_or(64));
        self.state = State::UploadSegments { toggle: false, size, data };
        SdoStep::Send(segment_request(false))
    }

    fn upload_segment(
        &mut self,
        payload: &[u8; 8],
        toggle: bool,
        size: Option<usize>,
        mut data: Vec<u8>,
    ) -> SdoStep {
        if payload[0] >> 5 != 0 {
            return self.protocol(
                format!("command {:02X} where an upload segment was due", payload[0]),
                AbortCode::BAD_COMMAND,
            );
        }
        if (payload[0] & 0x10 != 0) != toggle {
            return self.protocol("the segment's toggle bit did not alternate".into(), AbortCode::TOGGLE);
        }
        let len = 7 - usize::from((payload[0] >> 1) & 0x07);
        let last = payload[0] & 0x01 != 0;
        if len == 0 && !last {
            let reason = "a segment with no data that is not the last: the upload would never end".into();
            return self.protocol(reason, AbortCode::GENERAL);
        }
        data.extend_from_slice(&payload[1..1 + len]);
        if data.len() > size.unwrap_or(MAX_TRANSFER_BYTES) {
            return self.protocol(
                format!("more than the {} bytes announced", size.unwrap_or(MAX_TRANSFER_BYTES)),
                AbortCode::LENGTH,
            );
        }
        match (last, size) {
            (true, Some(size)) if data.len() != size => {
                self.protocol(format!("{} bytes of the {size} announced", data.len()), AbortCode::LENGTH)
            }
            (true, _) => SdoStep::Uploaded(data),
            (false, _) => {
                self.state = State::UploadSegments { toggle: !toggle, size, data };
                SdoStep::Send(segment_request(!toggle))
            }
        }
    }

    fn download_initiated(&mut self, payload: &[u8; 8], expedited: bool) -> SdoStep {
        if let Some(failed) = self.check_initiate(payload, 3, "download") {
            return failed;
        }
        if expedited {
            return SdoStep::Downloaded;
        }
        self.send_segment(false, 0)
    }

    fn download_segment_acknowledged(&mut self, payload: &[u8; 8], toggle: bool, sent: usize) -> SdoStep {
        if payload[0] >> 5 != 1 {
            return self.protocol(
                format!("command {:02X} where a segment's acknowledgement was due", payload[0]),
                AbortCode::BAD_COMMAND,
            );
        }
        if (payload[0] & 0x10 != 0) != toggle {
            return self
                .protocol("the acknowledgement's toggle bit did not alternate".into(), AbortCode::TOGGLE);
        }
        if sent == self.data.len() {
            return SdoStep::Downloaded;
        }
        self.send_segment(!toggle, sent)
    }

    fn send_segment(&mut self, toggle: bool, from: usize) -> SdoStep {
        let chunk = &self.data[from..self.data.len().min(from + 7)];
        let last = from + chunk.len() == self.data.len();
        let mut frame = [0u8; 8];
        frame[0] = (u8::from(toggle) << 4) | (((7 - chunk.len()) as u8) << 1) | u8::from(last);
        frame[1..1 + chunk.len()].copy_from_slice(chunk);
        self.state = State::DownloadSegments { toggle, sent: from + chunk.len() };
        SdoStep::Send(frame)
    }

    /// The initiate response's command (`specifier`: 2 for upload, 3 for download) and object.
    fn check_initiate(&mut self, payload: &[u8; 8], specifier: u8, what: &str) -> Option<SdoStep> {
        if payload[0] >> 5 != specifier {
            let reason = format!("command {:02X} where the {what}'s initiate response was due", payload[0]);
            return Some(self.protocol(reason, AbortCode::BAD_COMMAND));
        }
        let answered = Address::of(payload);
        (answered != self.address).then(|| {
            self.protocol(format!("an answer for {answered}, not {}", self.address), AbortCode::GENERAL)
        })
    }

    fn protocol(&mut self, reason: String, code: AbortCode) -> SdoStep {
        self.state = State::Done;
        SdoStep::Failed(SdoError::Protocol { reason, code }, Some(abort(self.address, code)))
    }
}

fn request(command: u8, address: Address, body: [u8; 4]) -> [u8; 8] {
    let [a, b, c] = address.multiplexer();
    [command, a, b, c, body[0], body[1], body[2], body[3]]
}

fn segment_request(toggle: bool) -> [u8; 8] {
    [0x60 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0]
}

/// The request of an expedited download of the first `len` (1..=4) bytes of `bytes` to
/// `address`, built without allocating (the bridge's START configuration).
pub fn expedited_download(address: Address, bytes: [u8; 4], len: usize) -> [u8; 8] {
    let len = len.clamp(1, 4);
    let mut body = [0; 4];
    body[..len].copy_from_slice(&bytes[..len]);
    request(0x23 | (((4 - len) as u8) << 2), address, body)
}

/// The request that starts an upload of `address`.
pub fn upload_request(address: Address) -> [u8; 8] {
    request(0x40, address, [0; 4])
}

/// What a server answered to an expedited request, read without allocating.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExpeditedAnswer {
    /// The download was taken.
    Downloaded,
    /// The upload's value, its first `len` bytes (little-endian).
    Uploaded {
        /// The bytes as a little-endian number.
        value: u32,
        /// How many (4 when the server did not say).
        len: usize,
    },
    /// The server aborted with this code.
    Aborted(AbortCode),
    /// An answer for another object, or one the bridge's expedited exchange does not take (a
    /// segmented upload): the client aborts it with this code.
    Unexpected(AbortCode),
}

/// Reads `payload`, the answer to an expedited request for `address`.
pub fn expedited_answer(address: Address, payload: &[u8]) -> ExpeditedAnswer {
    let Ok(payload) = <&[u8; 8]>::try_from(payload) else {
        return ExpeditedAnswer::Unexpected(AbortCode::GENERAL);
    };
    if Address::of(payload) != address {
        return ExpeditedAnswer::Unexpected(AbortCode::GENERAL);
    }
    let command = payload[0];
    match command >> 5 {
        4 => ExpeditedAnswer::Aborted(AbortCode(abort_code(payload))),
        3 => ExpeditedAnswer::Downloaded,
        2 if command & 0x02 != 0 => {
            let len = if command & 0x01 != 0 { 4 - usize::from((command >> 2) & 0x03) } else { 4 };
            let mut bytes = [0; 4];
            bytes[..len].copy_from_slice(&payload[4..4 + len]);
            ExpeditedAnswer::Uploaded { value: u32::from_le_bytes(bytes), len }
        }
        _ => ExpeditedAnswer::Unexpected(AbortCode::BAD_COMMAND),
    }
}

/// The abort frame for `address` with `code`.
pub fn abort(address: Address, code: AbortCode) -> [u8; 8] {
    request(0x80, address, code.0.to_le_bytes())
}

fn abort_code(payload: &[u8; 8]) -> u32 {
    u32::from_le_bytes([payload[4], payload[5], payload[6], payload[7]])
}

/// An SDO request named: its service and object.
pub fn describe_request(data: &[u8]) -> String {
    let Ok(payload) = <&[u8; 8]>::try_from(data) else { return "(malformed)".to_owned() };
    let address = Address::of(payload);
    match payload[0] >> 5 {
        0 => format!("download segment{}", if payload[0] & 1 != 0 { " (last)" } else { "" }),
        1 => format!("initiate download {address}"),
        2 => format!("initiate upload {address}"),
        3 => "upload segment".to_owned(),
        4 => format!("abort {address}: {}", AbortCode(abort_code(payload))),
        5 | 6 => format!("block transfer {address}"),
        _ => "(unknown command)".to_owned(),
    }
}

/// An SDO response named: its service and object.
pub fn describe_response(data: &[u8]) -> String {
    let Ok(payload) = <&[u8; 8]>::try_from(data) else { return "(malformed)".to_owned() };
    let address = Address::of(payload);
    match payload[0] >> 5 {
        0 => format!("upload segment{}", if payload[0] & 1 != 0 { " (last)" } else { "" }),
        1 => "download segment acknowledged".to_owned(),
        2 => format!("upload {address}"),
        3 => format!("download {address} acknowledged"),
        4 => format!("abort {address}: {}", AbortCode(abort_code(payload))),
        5 | 6 => format!("block transfer {address}"),
        _ => "(unknown command)".to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: Address = Address { index: 0x1018, subindex: 1 };

    #[test]
    fn an_expedited_upload_reads_the_bytes_the_size_bits_give() {
        let (mut client, request) = SdoClient::upload(IDENTITY);
        assert_eq!(request, [0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0]);
        assert_eq!(
            client.on_response(&[0x43, 0x18, 0x10, 0x01, 0x78, 0x56, 0x34, 0x12]),
            SdoStep::Uploaded(vec![0x78, 0x56, 0x34, 0x12])
        );
        let (mut client, _) = SdoClient::upload(IDENTITY);
        assert_eq!(
            client.on_response(&[0x4F, 0x18, 0x10, 0x01, 0x2A, 0, 0, 0]),
            SdoStep::Uploaded(vec![0x2A])
        );
        let (mut client, _) = SdoClient::upload(IDENTITY);
        assert_eq!(
            client.on_response(&[0x42, 0x18, 0x10, 0x01, 1, 2, 3, 4]),
            SdoStep::Uploaded(vec![1, 2, 3, 4]),
            "size not indicated: 4"
        );
    }

    #[test]
    fn a_segmented_upload_alternates_its_toggle_and_checks_the_size() {
        let name = Address { index: 0x1008, subindex: 0 };
        let (mut client, _) = SdoClient::upload(name);
        assert_eq!(
            client.on_response(&[0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0]),
            SdoStep::Send([0x60, 0, 0, 0, 0, 0, 0, 0])
        );
        assert_eq!(client.on_response(b"\x00hilbrid"), SdoStep::Send([0x70, 0, 0, 0, 0, 0, 0, 0]));
        assert_eq!(client.on_response(b"\x19ge!\0\0\0\0"), SdoStep::Uploaded(b"hilbridge!".to_vec()));
        for (segment, code) in [(b"\x01hilbrid", AbortCode::LENGTH), (b"\x10hilbrid", AbortCode::TOGGLE)] {
            let (mut client, _) = SdoClient::upload(name);
            client.on_response(&[0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0]);
            let step = client.on_response(segment);
            assert!(
                matches!(step, SdoStep::Failed(SdoError::Protocol { code: c, .. }, Some(_)) if c == code),
                "{step:?}"
            );
        }
    }

    #[test]
    fn an_abort_is_decoded_and_a_wrong_answer_is_aborted_by_the_client() {
        let (mut client, _) = SdoClient::upload(IDENTITY);
        let step = client.on_response(&[0x80, 0x18, 0x10, 0x01, 0x00, 0x00, 0x02, 0x06]);
        let SdoStep::Failed(error, None) = step else { panic!("{step:?}") };
        assert_eq!(
            error.to_string(),
            "aborted by the node: 06020000 (object does not exist in the object dictionary)"
        );
        let (mut client, _) = SdoClient::upload(IDENTITY);
        let step = client.on_response(&[0x43, 0x18, 0x10, 0x02, 1, 2, 3, 4]);
        assert_eq!(
            step,
            SdoStep::Failed(
                SdoError::Protocol {
                    reason: "an answer for 1018:02, not 1018:01".into(),
                    code: AbortCode::GENERAL
                },
                Some([0x80, 0x18, 0x10, 0x01, 0x00, 0x00, 0x00, 0x08])
            )
        );
        let (mut client, _) = SdoClient::upload(IDENTITY);
        assert!(matches!(
            client.on_response(&[0x60, 0x18, 0x10, 0x01, 0, 0, 0, 0]),
            SdoStep::Failed(SdoError::Protocol { .. }, Some(_))
        ));
        assert_eq!(
            AbortCode(0x0123_4567).to_string(),
            "01234567 (not a CiA 301 code; manufacturer specific?)"
        );
        let (mut client, _) = SdoClient::upload(IDENTITY);
        assert_eq!(client.timed_out(), [0x80, 0x18, 0x10, 0x01, 0x00, 0x00, 0x04, 0x05]);
    }

    #[test]
    fn an_empty_segment_that_is_not_the_last_and_an_abort_for_another_object_are_protocol_errors() {
        let name = Address { index: 0x1008, subindex: 0 };
        let (mut client, _) = SdoClient::upload(name);
        client.on_response(&[0x41, 0x08, 0x10, 0x00, 0, 0, 0, 0]);
        let step = client.on_response(&[0x0E, 0, 0, 0, 0, 0, 0, 0]);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!(code, AbortCode::GENERAL);
        assert!(reason.contains("would never end"), "{reason}");
        let (mut client, _) = SdoClient::upload(IDENTITY);
        let step = client.on_response(&[0x80, 0x00, 0x30, 0x00, 0x00, 0x00, 0x02, 0x06]);
        let SdoStep::Failed(SdoError::Protocol { reason, .. }, Some(abort)) = step else {
            panic!("{step:?}")
        };
        assert_eq!(reason, "the node aborted 3000:00, not the object asked for (1018:01)");
        assert_eq!(abort[1..4], [0x18, 0x10, 0x01], "the client aborts its own transfer");
    }

    #[test]
    fn a_download_is_expedited_up_to_four_bytes_and_segmented_beyond() {
        let heartbeat = Address { index: 0x1017, subindex: 0 };
        let (mut client, request) = SdoClient::download(heartbeat, vec![0xE8, 0x03]);
        assert_eq!(request, [0x2B, 0x17, 0x10, 0x00, 0xE8, 0x03, 0, 0]);
        assert_eq!(client.on_response(&[0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0]), SdoStep::Downloaded);
        let text = Address { index: 0x2000, subindex: 0 };
        let (mut client, request) = SdoClient::download(text, b"underwater".to_vec());
        assert_eq!(request, [0x21, 0x00, 0x20, 0x00, 10, 0, 0, 0]);
        assert_eq!(client.on_response(&[0x60, 0x00, 0x20, 0x00, 0, 0, 0, 0]), SdoStep::Send(*b"\x00underwa"));
        assert_eq!(client.on_response(&[0x20, 0, 0, 0, 0, 0, 0, 0]), SdoStep::Send(*b"\x19ter\0\0\0\0"));
        let step = client.on_response(&[0x20, 0, 0, 0, 0, 0, 0, 0]);
        assert!(
            matches!(step, SdoStep::Failed(SdoError::Protocol { code: AbortCode::TOGGLE, .. }, Some(_))),
            "{step:?}"
        );
    }

    #[test]
    fn an_upload_larger_than_the_limit_a_short_frame_and_an_answer_after_the_end_are_aborted() {
        let name = Address { index: 0x1008, subindex: 0 };
        let offer = |size: u32| {
            let [a, b, c, d] = size.to_le_bytes();
            let (mut client, _) = SdoClient::upload(name);
            client.on_response(&[0x41, 0x08, 0x10, 0x00, a, b, c, d])
        };
        assert_eq!(offer(MAX_TRANSFER_BYTES as u32), SdoStep::Send(segment_request(false)));
        let step = offer(MAX_TRANSFER_BYTES as u32 + 1);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(abort)) = step else {
            panic!("{step:?}")
        };
        assert_eq!(
            (reason.as_str(), code),
            ("the node offers 1048577 bytes, more than 1048576", AbortCode::OUT_OF_MEMORY)
        );
        assert_eq!(abort, [0x80, 0x08, 0x10, 0x00, 0x05, 0x00, 0x04, 0x05]);
        let (mut client, _) = SdoClient::upload(IDENTITY);
        let step = client.on_response(&[0x43, 0x18, 0x10]);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!((reason.as_str(), code), ("a response of 3 bytes, not 8", AbortCode::GENERAL));
        let (mut client, _) = SdoClient::upload(IDENTITY);
        client.on_response(&[0x4F, 0x18, 0x10, 0x01, 0x2A, 0, 0, 0]);
        let step = client.on_response(&[0x4F, 0x18, 0x10, 0x01, 0x2A, 0, 0, 0]);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!((reason.as_str(), code), ("a response after the transfer ended", AbortCode::BAD_COMMAND));
    }

    #[test]
    fn an_unsized_segmented_upload_ends_at_its_last_segment_and_a_short_one_is_refused() {
        let name = Address { index: 0x1008, subindex: 0 };
        let (mut client, _) = SdoClient::upload(name);
        assert_eq!(
            client.on_response(&[0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0]),
            SdoStep::Send(segment_request(false))
        );
        assert_eq!(client.on_response(b"\x00hilbrid"), SdoStep::Send(segment_request(true)));
        assert_eq!(client.on_response(b"\x17ge!!\0\0\0"), SdoStep::Uploaded(b"hilbridge!!".to_vec()));
        let (mut client, _) = SdoClient::upload(name);
        client.on_response(&[0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0]);
        let step = client.on_response(b"\x05hilbr\0\0");
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!((reason.as_str(), code), ("5 bytes of the 10 announced", AbortCode::LENGTH));
        let (mut client, _) = SdoClient::upload(name);
        client.on_response(&[0x41, 0x08, 0x10, 0x00, 3, 0, 0, 0]);
        let step = client.on_response(b"\x00hilbrid");
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!((reason.as_str(), code), ("more than the 3 bytes announced", AbortCode::LENGTH));
        let (mut client, _) = SdoClient::upload(name);
        client.on_response(&[0x41, 0x08, 0x10, 0x00, 3, 0, 0, 0]);
        let step = client.on_response(&[0x20, 0, 0, 0, 0, 0, 0, 0]);
        let SdoStep::Failed(SdoError::Protocol { reason, .. }, _) = step else { panic!("{step:?}") };
        assert_eq!(reason, "command 20 where an upload segment was due");
    }

    #[test]
    fn a_download_checks_each_acknowledgement_and_ends_when_every_byte_is_acknowledged() {
        let text = Address { index: 0x2000, subindex: 0 };
        let (mut client, _) = SdoClient::download(text, b"fourteen bytes".to_vec());
        assert_eq!(client.on_response(&[0x60, 0x00, 0x20, 0x00, 0, 0, 0, 0]), SdoStep::Send(*b"\x00fourtee"));
        assert_eq!(client.on_response(&[0x20, 0, 0, 0, 0, 0, 0, 0]), SdoStep::Send(*b"\x11n bytes"));
        assert_eq!(client.on_response(&[0x30, 0, 0, 0, 0, 0, 0, 0]), SdoStep::Downloaded);
        let (mut client, _) = SdoClient::download(text, b"fourteen bytes".to_vec());
        client.on_response(&[0x60, 0x00, 0x20, 0x00, 0, 0, 0, 0]);
        let step = client.on_response(&[0x60, 0, 0, 0, 0, 0, 0, 0]);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!(reason, "command 60 where a segment's acknowledgement was due");
        assert_eq!(code, AbortCode::BAD_COMMAND);
        let (mut client, request) = SdoClient::download(text, vec![1, 2, 3, 4]);
        assert_eq!(request, [0x23, 0x00, 0x20, 0x00, 1, 2, 3, 4]);
        let step = client.on_response(&[0x43, 0x00, 0x20, 0x00, 0, 0, 0, 0]);
        let SdoStep::Failed(SdoError::Protocol { reason, code }, Some(_)) = step else { panic!("{step:?}") };
        assert_eq!(reason, "command 43 where the download's initiate response was due");
        assert_eq!(code, AbortCode::BAD_COMMAND);
        let (mut client, request) = SdoClient::download(text, vec![7]);
        assert_eq!(request, [0x2F, 0x00, 0x20, 0x00, 7, 0, 0, 0]);
        assert_eq!(client.address(), text);
        assert_eq!(client.on_response(&[0x60, 0x00, 0x20, 0x00, 0, 0, 0, 0]), SdoStep::Downloaded);
    }

    #[test]
    fn the_bridges_expedited_exchange_is_built_and_read_without_allocating() {
        let mode = Address { index: 0x6060, subindex: 0 };
        assert_eq!(expedited_download(mode, [8, 9, 9, 9], 1), [0x2F, 0x60, 0x60, 0x00, 8, 0, 0, 0]);
        assert_eq!(
            expedited_download(mode, [0xE8, 0x03, 9, 9], 2),
            [0x2B, 0x60, 0x60, 0x00, 0xE8, 0x03, 0, 0]
        );
        assert_eq!(expedited_download(mode, [1, 2, 3, 9], 3), [0x27, 0x60, 0x60, 0x00, 1, 2, 3, 0]);
        assert_eq!(expedited_download(mode, [1, 2, 3, 4], 9), [0x23, 0x60, 0x60, 0x00, 1, 2, 3, 4]);
        assert_eq!(upload_request(mode), [0x40, 0x60, 0x60, 0x00, 0, 0, 0, 0]);
        let answer = |payload: &[u8]| expedited_answer(mode, payload);
        assert_eq!(answer(&[0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0]), ExpeditedAnswer::Downloaded);
        assert_eq!(
            answer(&[0x4F, 0x60, 0x60, 0x00, 8, 7, 7, 7]),
            ExpeditedAnswer::Uploaded { value: 8, len: 1 }
        );
        assert_eq!(
            answer(&[0x4B, 0x60, 0x60, 0x00, 1, 2, 7, 7]),
            ExpeditedAnswer::Uploaded { value: 0x0201, len: 2 }
        );
        assert_eq!(
            answer(&[0x42, 0x60, 0x60, 0x00, 1, 2, 3, 4]),
            ExpeditedAnswer::Uploaded { value: 0x0403_0201, len: 4 },
            "size not indicated"
        );
        assert_eq!(
            answer(&[0x47, 0x60, 0x60, 0x00, 1, 2, 3, 7]),
            ExpeditedAnswer::Uploaded { value: 0x03_0201, len: 3 }
        );
        assert_eq!(
            answer(&[0x43, 0x60, 0x60, 0x00, 1, 2, 3, 4]),
            ExpeditedAnswer::Uploaded { value: 0x0403_0201, len: 4 }
        );
        assert_eq!(
            answer(&[0x4A, 0x60, 0x60, 0x00, 1, 2, 3, 4]),
            ExpeditedAnswer::Uploaded { value: 0x0403_0201, len: 4 },
            "the size bits of an answer that indicates no size are not read"
        );
        assert_eq!(
            answer(&[0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06]),
            ExpeditedAnswer::Aborted(AbortCode(0x0609_0030))
        );
        assert_eq!(
            answer(&[0x41, 0x60, 0x60, 0x00, 9, 0, 0, 0]),
            ExpeditedAnswer::Unexpected(AbortCode::BAD_COMMAND)
        );
        assert_eq!(
            answer(&[0x20, 0x60, 0x60, 0x00, 0, 0, 0, 0]),
            ExpeditedAnswer::Unexpected(AbortCode::BAD_COMMAND)
        );
        assert_eq!(
            answer(&[0x60, 0x61, 0x60, 0x00, 0, 0, 0, 0]),
            ExpeditedAnswer::Unexpected(AbortCode::GENERAL)
        );
        assert_eq!(
            answer(&[0x60, 0x60, 0x60, 0x01, 0, 0, 0, 0]),
            ExpeditedAnswer::Unexpected(AbortCode::GENERAL)
        );
        assert_eq!(answer(&[0x60, 0x60, 0x60]), ExpeditedAnswer::Unexpected(AbortCode::GENERAL));
    }

    #[test]
    fn requests_and_responses_are_named_for_a_trace() {
        let named: [([u8; 8], &str, &str); 9] = [
            ([0x00, 1, 2, 3, 4, 5, 6, 7], "download segment", "upload segment"),
            ([0x01, 1, 2, 3, 4, 5, 6, 7], "download segment (last)", "upload segment (last)"),
            (
                [0x23, 0x17, 0x10, 0x00, 0xE8, 0x03, 0, 0],
                "initiate download 1017:00",
                "download segment acknowledged",
            ),
            ([0x43, 0x18, 0x10, 0x01, 1, 2, 3, 4], "initiate upload 1018:01", "upload 1018:01"),
            ([0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0], "upload segment", "download 1017:00 acknowledged"),
            (
                [0x80, 0x18, 0x10, 0x01, 0x00, 0x00, 0x04, 0x05],
                "abort 1018:01: 05040000 (SDO protocol timed out)",
                "abort 1018:01: 05040000 (SDO protocol timed out)",
            ),
            ([0xA0, 0x00, 0x20, 0x00, 0, 0, 0, 0], "block transfer 2000:00", "block transfer 2000:00"),
            ([0xC0, 0x00, 0x20, 0x00, 0, 0, 0, 0], "block transfer 2000:00", "block transfer 2000:00"),
            ([0xE0, 0, 0, 0, 0, 0, 0, 0], "(unknown command)", "(unknown command)"),
        ];
        for (payload, request, response) in named {
            assert_eq!(describe_request(&payload), request, "{payload:02X?} as a request");
            assert_eq!(describe_response(&payload), response, "{payload:02X?} as a response");
        }
        assert_eq!(describe_request(&[0x40]), "(malformed)");
        assert_eq!(describe_response(&[0x40; 9]), "(malformed)");
    }

    #[test]
    fn every_abort_code_has_its_cia_301_meaning_and_an_error_says_what_to_check() {
        for (code, meaning) in ABORT_CODES {
            assert_eq!(AbortCode(code).meaning(), Some(meaning));
        }
        assert_eq!(AbortCode::TOGGLE.meaning(), Some("toggle bit not alternated"));
        assert_eq!(
            AbortCode::LENGTH.to_string(),
            "06070010 (data type does not match, length of service parameter does not match)"
        );
        assert_eq!(AbortCode(0x0800_0025).meaning(), None);
        let protocol =
            SdoError::Protocol { reason: "a response of 3 bytes, not 8".into(), code: AbortCode::GENERAL };
        assert_eq!(
            protocol.to_string(),
            "a response of 3 bytes, not 8; aborted with 08000000 (general error)"
        );
        assert!(SdoError::TimedOut.to_string().starts_with("no answer (hint: is the node on the bus"));
        assert_eq!(Address { index: 0x1A00, subindex: 0x1F }.to_string(), "1A00:1F");
    }
}
