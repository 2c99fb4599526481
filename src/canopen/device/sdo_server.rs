//! An emulated node's SDO server (CiA 301 7.2.4), sans-I/O: expedited and segmented download
//! and upload of one object at a time against its [`Dictionary`], the toggle bit checked on
//! every segment, the size a client indicates checked against what it sent, and every refusal
//! answered with its abort code. Block transfer is not served (abort 0504 0001, as a node
//! without it answers).

use super::dictionary::Dictionary;
use crate::canopen::sdo::{AbortCode, Address};

/// The largest object a segmented download takes.
pub(super) const MAX_DOWNLOAD_BYTES: usize = 4096;

/// A segmented transfer in progress.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Transfer {
    Download { address: Address, size: Option<usize>, toggle: bool, data: Vec<u8> },
    Upload { address: Address, toggle: bool, sent: usize },
}

/// The server of one node.
#[derive(Clone, Debug, Default)]
pub struct SdoServer {
    transfer: Option<Transfer>,
}

impl SdoServer {
    /// The answer to one request (from 0x600 + node), `None` for a client's abort (which
    /// needs none) or a frame that is not 8 bytes.
    pub fn answer(&mut self, dictionary: &mut Dictionary, request: &[u8]) -> Option<[u8; 8]> {
        let request: &[u8; 8] = request.try_into().ok()?;
        let address = Address { index: u16::from_le_bytes([request[1], request[2]]), subindex: request[3] };
        let command = request[0];
        let answer = match command >> 5 {
            4 => {
                self.transfer = None;
                return None;
            }
            1 => self.initiate_download(dictionary, address, request),
            2 => self.initiate_upload(dictionary, address),
            0 => self.download_segment(dictionary, request),
            3 => self.upload_segment(dictionary, request),
            _ => Err((address, AbortCode::BAD_COMMAND)),
        };
        Some(answer.unwrap_or_else(|(address, code)| {
            self.transfer = None;
            abort_frame(address, code)
        }))
    }

    fn initiate_download(
        &mut self,
        dictionary: &mut Dictionary,
        address: Address,
        request: &[u8; 8],
    ) -> Result<[u8; 8], (Address, AbortCode)> {
        let command = request[0];
        let (expedited, sized) = (command & 0x02 != 0, command & 0x01 != 0);
        self.transfer = None;
        if expedited {
            let len = if sized { 4 - usize::from((command >> 2) & 0x03) } else { 4 };
            dictionary.write(address, &request[4..4 + len]).map_err(|code| (address, code))?;
            return Ok(response(0x60, address));
        }
        let size =
            sized.then(|| u32::from_le_bytes([request[4], request[5], request[6], request[7]]) as usize);
        if size.is_some_and(|size| size > MAX_DOWNLOAD_BYTES) {
            return Err((address, AbortCode::OUT_OF_MEMORY));
        }
        dictionary.read(address).map_err(|code| (address, code))?;
        let data = Vec::with_capacity(size.unwrap_or(16));
        self.transfer = Some(Transfer::Download { address, size, toggle: false, data });
        Ok(response(0x60, address))
    }

    fn download_segment(
        &mut self,
        dictionary: &mut Dictionary,
        request: &[u8; 8],
    ) -> Result<[u8; 8], (Address, AbortCode)> {
        let Some(Transfer::Download { address, size, toggle, mut data }) = self.transfer.take() else {
            return Err((Address { index: 0, subindex: 0 }, AbortCode::BAD_COMMAND));
        };
        let command = request[0];
        if (command & 0x10 != 0) != toggle {
            return Err((address, AbortCode::TOGGLE));
        }
        let len = 7 - usize::from((command >> 1) & 0x07);
        data.extend_from_slice(&request[1..1 + len]);
        if data.len() > size.unwrap_or(MAX_DOWNLOAD_BYTES) {
            return Err((address, AbortCode::LENGTH));
        }
        let acknowledgement = [0x20 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0];
        if command & 0x01 == 0 {
            self.transfer = Some(Transfer::Download { address, size, toggle: !toggle, data });
            return Ok(acknowledgement);
        }
        if size.is_some_and(|size| size != data.len()) {
            return Err((address, AbortCode::LENGTH));
        }
        dictionary.write(address, &data).map_err(|code| (address, code))?;
        Ok(acknowledgement)
    }

    fn initiate_upload(
        &mut self,
        dictionary: &Dictionary,
        address: Address,
    ) -> Result<[u8; 8], (Address, AbortCode)> {
        self.transfer = None;
        let value = dictionary.read(address).map_err(|code| (address, code))?;
        let mut frame = response(0x40, address);
        if (1..=4).contains(&value.len()) {
            frame[0] = 0x43 | (((4 - value.len()) as u8) << 2);
            frame[4..4 + value.len()].copy_from_slice(value);
            return Ok(frame);
        }
        frame[0] = 0x41;
        frame[4..8].copy_from_slice(&(value.len() as u32).to_le_bytes());
        self.transfer = Some(Transfer::Upload { address, toggle: false, sent: 0 });
        Ok(frame)
    }

    fn upload_segment(
        &mut self,
        dictionary: &Dictionary,
        request: &[u8; 8],
    ) -> Result<[u8; 8], (Address, AbortCode)> {
        let Some(Transfer::Upload { address, toggle, sent }) = self.transfer.take() else {
            return Err((Address { index: 0, subindex: 0 }, AbortCode::BAD_COMMAND));
        };
        if (request[0] & 0x10 != 0) != toggle {
            return Err((address, AbortCode::TOGGLE));
        }
        let value = dictionary.read(address).map_err(|code| (address, code))?;
        let chunk = &value[sent.min(value.len())..value.len().min(sent + 7)];
        let last = sent + chunk.len() >= value.len();
        let mut frame = [0u8; 8];
        frame[0] = (u8::from(toggle) << 4) | (((7 - chunk.len()) as u8) << 1) | u8::from(last);
        frame[1..1 + chunk.len()].copy_from_slice(chunk);
        if !last {
            self.transfer = Some(Transfer::Upload { address, toggle: !toggle, sent: sent + chunk.len() });
        }
        Ok(frame)
    }
}

fn response(command: u8, address: Address) -> [u8; 8] {
    let [low, high] = address.index.to_le_bytes();
    [command, low, high, address.subindex, 0, 0, 0, 0]
}

fn abort_frame(address: Address, code: AbortCode) -> [u8; 8] {
    let mut frame = response(0x80, address);
    frame[4..8].copy_from_slice(&code.0.to_le_bytes());
    frame
}
