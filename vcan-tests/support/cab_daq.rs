//! A cab DAQ played for the commissioning tests, on any transport: every from_rig message of a
//! profile sent at a fixed period, each signal at the physical value the test sets (the counts a
//! real ADC sends), analog signals with a deterministic ±1 count of noise and rolling counters
//! counting, buttons pressed through a sequence of levels frame by frame (a bouncing contact).
//! It counts the frames it has sent since each change, so a test waits on frames, not on time.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hilbridge::frame::Frame;
use hilbridge::profile::{ChannelMap, Direction};
use hilbridge::transport::{AnyTransport, CanTransport};

/// The noise added to an analog signal, frame by frame, counts (mean zero over three frames).
const NOISE: [f64; 3] = [0.0, 1.0, -1.0];

struct State {
    values: Vec<f64>,
    sequences: Vec<VecDeque<(f64, u32)>>,
    frames: u64,
    changed_at: u64,
    silent: bool,
}

/// The DAQ, sending until dropped.
pub struct CabDaq {
    map: ChannelMap,
    state: Arc<(Mutex<State>, Condvar)>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl CabDaq {
    /// Starts sending every from_rig message of `map` each `period` on `transport`; every
    /// signal at 0 until set.
    pub fn start(map: ChannelMap, mut transport: AnyTransport, period: Duration) -> CabDaq {
        let state = State {
            values: vec![0.0; map.signals.len()],
            sequences: vec![VecDeque::new(); map.signals.len()],
            frames: 0,
            changed_at: 0,
            silent: false,
        };
        let state = Arc::new((Mutex::new(state), Condvar::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (shared, stopping, frames_map) = (Arc::clone(&state), Arc::clone(&stop), map.clone());
        let thread = std::thread::spawn(move || {
            while !stopping.load(Ordering::Relaxed) {
                send_all(&frames_map, &shared, &mut transport);
                std::thread::sleep(period);
            }
        });
        CabDaq { map, state, stop, thread: Some(thread) }
    }

    fn signal(&self, name: &str) -> usize {
        let (message, signal) = name.split_once('.').unwrap();
        let m = self.map.messages.iter().position(|m| m.name == message).unwrap_or_else(|| panic!("{name}"));
        let range = self.map.messages[m].signals.clone();
        range.clone().find(|&s| self.map.signals[s].name == signal).unwrap_or_else(|| panic!("{name}"))
    }

    /// Sets `message.signal` to a physical value from the next frame on.
    pub fn set(&self, name: &str, value: f64) {
        let signal = self.signal(name);
        let mut state = self.state.0.lock().unwrap();
        state.values[signal] = value;
        state.changed_at = state.frames;
    }

    /// Sends `message.signal` through `levels`, each for its number of frames, then holds the last.
    pub fn sequence(&self, name: &str, levels: &[(f64, u32)]) {
        let signal = self.signal(name);
        let mut state = self.state.0.lock().unwrap();
        state.sequences[signal] = levels.iter().copied().collect();
        state.changed_at = state.frames;
    }

    /// Stops sending (a DAQ unplugged) or starts again.
    pub fn silence(&self, silent: bool) {
        let mut state = self.state.0.lock().unwrap();
        state.silent = silent;
        state.changed_at = state.frames;
    }

    /// Waits until every message has gone out `frames` times since the last change and every
    /// sequence has played out.
    pub fn settle(&self, frames: u64) {
        let (lock, ready) = &*self.state;
        let state = lock.lock().unwrap();
        let settled =
            |s: &mut State| s.frames < s.changed_at + frames || s.sequences.iter().any(|q| !q.is_empty());
        let (_state, timeout) = ready.wait_timeout_while(state, Duration::from_secs(20), settled).unwrap();
        assert!(!timeout.timed_out(), "the DAQ did not send {frames} frames in 20 s");
    }
}

impl Drop for CabDaq {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            thread.join().unwrap();
        }
    }
}

/// One round of every from_rig message, each signal at its value (an analog one with its noise,
/// a counter counting, a sequence's next level).
fn send_all(map: &ChannelMap, shared: &(Mutex<State>, Condvar), transport: &mut AnyTransport) {
    let mut state = shared.0.lock().unwrap();
    if !state.silent {
        let round = state.frames;
        for (message, spec) in map.messages.iter().enumerate() {
            if spec.direction != Direction::FromRig {
                continue;
            }
            let mut payload = [0u8; 64];
            for signal in spec.signals.clone() {
                let value = value_now(map, &mut state, signal, message, round);
                map.signals[signal].codec.encode(&mut payload, value);
            }
            let frame = Frame::data_frame(spec.id, &payload[..usize::from(spec.dlc)]).unwrap();
            let _ = transport.try_send(&frame);
        }
    }
    state.frames += 1;
    shared.1.notify_all();
}

fn value_now(map: &ChannelMap, state: &mut State, signal: usize, message: usize, round: u64) -> f64 {
    let spec = &map.signals[signal];
    if let Some((level, left)) = state.sequences[signal].front_mut() {
        let value = *level;
        *left -= 1;
        if *left == 0 {
            state.sequences[signal].pop_front();
        }
        state.values[signal] = value;
        return value;
    }
    let length = spec.codec.layout.length();
    if spec.name == "sequence" {
        return (round % (1 << length)) as f64;
    }
    let analog = length > 1 && spec.values.is_empty();
    let noise = if analog { NOISE[((round + message as u64) % 3) as usize] } else { 0.0 };
    state.values[signal] + noise
}
