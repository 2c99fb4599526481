//! An in-process virtual CAN bus, like python-can's `virtual` interface, made for tests.
//!
//! Every port sees the frames the other ports send (its own too with loopback), in one global
//! delivery order: a send takes the bus lock, so all ports see sends in the same order. Each
//! port has a bounded queue; a frame that finds it full is dropped and counted in that port's
//! `rx_dropped`. Fault hooks let a test drop the next n frames, hold the bus off, delay frames by
//! a number of receive polls (deterministic, unlike a wall-clock delay), or corrupt payloads.
//! Named buses (`virtual:rig`) live in a process-wide registry so a CLI spec can find them.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use tokio::sync::Notify;

use super::{
    AsyncCanTransport, BusError, BusErrorKind, BusState, CanTransport, Health, Received, SendOutcome,
};
use crate::frame::Frame;

/// The default queue length of a port.
pub const DEFAULT_QUEUE_CAPACITY: usize = 4096;

/// A virtual bus; clones share it.
#[derive(Clone, Debug)]
pub struct VirtualBus {
    shared: Arc<Shared>,
}

#[derive(Debug)]
struct Shared {
    name: String,
    inner: Mutex<BusInner>,
}

#[derive(Debug)]
struct BusInner {
    ports: Vec<PortSlot>,
    queue_capacity: usize,
    sent: u64,
    faults: Faults,
}

#[derive(Debug)]
struct PortSlot {
    queue: VecDeque<Delivery>,
    overflow: u64,
    attached: bool,
    loopback: bool,
    notify: Arc<Notify>,
}

#[derive(Clone, Copy, Debug)]
struct Delivery {
    frame: Frame,
    hold_polls: u32,
}

#[derive(Clone, Copy, Debug, Default)]
struct Faults {
    drop_next: u64,
    bus_off: bool,
    delay_next: u64,
    delay_polls: u32,
    corrupt_next: u64,
    corrupt_xor: u8,
}

fn registry() -> &'static Mutex<HashMap<String, VirtualBus>> {
    static REGISTRY: OnceLock<Mutex<HashMap<String, VirtualBus>>> = OnceLock::new();
    REGISTRY.get_or_init(Default::default)
}

impl VirtualBus {
    /// A new, unnamed bus whose ports queue up to `queue_capacity` frames each.
    pub fn new(queue_capacity: usize) -> VirtualBus {
        VirtualBus::build(String::from("virtual"), queue_capacity)
    }

    /// The bus of this name in this process, created on first use.
    pub fn named(name: &str) -> VirtualBus {
        let mut buses = registry().lock().unwrap_or_else(|e| e.into_inner());
        buses
            .entry(name.to_owned())
            .or_insert_with(|| VirtualBus::build(name.to_owned(), DEFAULT_QUEUE_CAPACITY))
            .clone()
    }

    fn build(name: String, queue_capacity: usize) -> VirtualBus {
        let inner = BusInner { ports: Vec::new(), queue_capacity, sent: 0, faults: Faults::default() };
        VirtualBus { shared: Arc::new(Shared { name, inner: Mutex::new(inner) }) }
    }

    /// The bus's name.
    pub fn name(&self) -> &str {
        &self.shared.name
    }

    /// A new port that does not receive its own frames.
    pub fn attach(&self) -> VirtualPort {
        self.attach_with_loopback(false)
    }

    /// A new port; with `loopback` it also receives what it sends (SocketCAN `recv_own_msgs`).
    pub fn attach_with_loopback(&self, loopback: bool) -> VirtualPort {
        let mut inner = self.lock();
        let capacity = inner.queue_capacity;
        let notify = Arc::new(Notify::new());
        let slot = PortSlot {
            queue: VecDeque::with_capacity(capacity),
            overflow: 0,
            attached: true,
            loopback,
            notify: notify.clone(),
        };
        inner.ports.push(slot);
        VirtualPort {
            shared: self.shared.clone(),
            index: inner.ports.len() - 1,
            health: Health::default(),
            notify,
        }
    }

    /// Frames sent on the bus so far, by all ports (including dropped ones).
    pub fn sent(&self) -> u64 {
        self.lock().sent
    }

    /// Fault: the next `count` frames sent are lost on the wire; senders see success.
    pub fn drop_next(&self, count: u64) {
        self.lock().faults.drop_next = count;
    }

    /// Fault: the bus is off (sends fail with `BusOff`) or back on.
    pub fn set_bus_off(&self, off: bool) {
        self.lock().faults.bus_off = off;
    }

    /// Fault: the next `count` frames become visible to a port only after it has polled
    /// `polls` more times; frames behind them wait too, so the order stays.
    pub fn delay_next(&self, count: u64, polls: u32) {
        let mut inner = self.lock();
        inner.faults.delay_next = count;
        inner.faults.delay_polls = polls;
    }

    /// Fault: the next `count` frames arrive with every data byte XORed with `xor`.
    pub fn corrupt_next(&self, count: u64, xor: u8) {
        let mut inner = self.lock();
        inner.faults.corrupt_next = count;
        inner.faults.corrupt_xor = xor;
    }

    fn lock(&self) -> MutexGuard<'_, BusInner> {
        lock(&self.shared)
    }
}

/// One node on a virtual bus.
#[derive(Debug)]
pub struct VirtualPort {
    shared: Arc<Shared>,
    index: usize,
    health: Health,
    notify: Arc<Notify>,
}

fn lock(shared: &Shared) -> MutexGuard<'_, BusInner> {
    shared.inner.lock().unwrap_or_else(|e| e.into_inner())
}

impl VirtualPort {
    /// The bus this port is on.
    pub fn bus_name(&self) -> &str {
        &self.shared.name
    }
}

impl BusInner {
    fn apply_faults(&mut self, frame: &Frame) -> Option<Delivery> {
        self.sent += 1;
        let faults = &mut self.faults;
        if faults.drop_next > 0 {
            faults.drop_next -= 1;
            return None;
        }
        let mut frame = *frame;
        if faults.corrupt_next > 0 {
            faults.corrupt_next -= 1;
            let len = frame.len();
            frame.padded_mut()[..len].iter_mut().for_each(|b| *b ^= faults.corrupt_xor);
        }
        let mut hold_polls = 0;
        if faults.delay_next > 0 {
            faults.delay_next -= 1;
            hold_polls = faults.delay_polls;
        }
        Some(Delivery { frame, hold_polls })
    }

    fn deliver(&mut self, from: usize, delivery: Delivery) {
        let capacity = self.queue_capacity;
        for (index, port) in self.ports.iter_mut().enumerate() {
            if !port.attached || (index == from && !port.loopback) {
                continue;
            }
            if port.queue.len() >= capacity {
                port.overflow += 1;
                continue;
            }
            port.queue.push_back(delivery);
            port.notify.notify_one();
        }
    }
}

impl CanTransport for VirtualPort {
    fn try_recv(&mut self) -> Result<Option<Received>, BusError> {
        let mut inner = lock(&self.shared);
        let slot = &mut inner.ports[self.index];
        self.health.rx_dropped = slot.overflow;
        let Some(front) = slot.queue.front_mut() else { return Ok(None) };
        if front.hold_polls > 0 {
            front.hold_polls -= 1;
            return Ok(None);
        }
        let delivery = slot.queue.pop_front().expect("front exists");
        drop(inner);
        self.health.count_received(&delivery.frame);
        Ok(Some(Received { frame: delivery.frame, timestamp_ns: None }))
    }

    fn try_send(&mut self, frame: &Frame) -> Result<SendOutcome, BusError> {
        let mut inner = lock(&self.shared);
        if inner.faults.bus_off {
            self.health.state = BusState::BusOff;
            return Err(BusError::of(BusErrorKind::BusOff));
        }
        self.health.state = BusState::Active;
        if let Some(delivery) = inner.apply_faults(frame) {
            inner.deliver(self.index, delivery);
        }
        self.health.tx_frames += 1;
        Ok(SendOutcome::Sent)
    }

    fn health(&self) -> Health {
        let mut health = self.health;
        health.rx_dropped = lock(&self.shared).ports[self.index].overflow;
        health
    }
}

impl AsyncCanTransport for VirtualPort {
    async fn recv(&mut self) -> Result<Received, BusError> {
        loop {
            let notify = self.notify.clone();
            let notified = notify.notified();
            if let Some(received) = self.try_recv()? {
                return Ok(received);
            }
            notified.await;
        }
    }

    async fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.try_send(frame).map(|_| ())
    }
}

impl Drop for VirtualPort {
    fn drop(&mut self) {
        let mut inner = lock(&self.shared);
        let slot = &mut inner.ports[self.index];
        slot.attached = false;
        slot.queue.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    fn frame(id: u16, byte: u8) -> Frame {
        Frame::classic(CanId::Standard(id), &[byte]).unwrap()
    }

    fn drain(port: &mut VirtualPort) -> Vec<Frame> {
        std::iter::from_fn(|| port.try_recv().unwrap().map(|r| r.frame)).collect()
    }

    #[test]
    fn every_port_sees_the_others_in_one_global_order() {
        let bus = VirtualBus::new(16);
        let (mut a, mut b, mut c) = (bus.attach(), bus.attach(), bus.attach_with_loopback(true));
        a.try_send(&frame(1, 0)).unwrap();
        b.try_send(&frame(2, 0)).unwrap();
        c.try_send(&frame(3, 0)).unwrap();
        a.try_send(&frame(4, 0)).unwrap();
        assert_eq!(drain(&mut a), [frame(2, 0), frame(3, 0)]);
        assert_eq!(drain(&mut b), [frame(1, 0), frame(3, 0), frame(4, 0)]);
        assert_eq!(drain(&mut c), [frame(1, 0), frame(2, 0), frame(3, 0), frame(4, 0)]);
        assert_eq!(bus.sent(), 4);
    }

    #[test]
    fn a_full_queue_drops_and_counts() {
        let bus = VirtualBus::new(2);
        let (mut tx, mut rx) = (bus.attach(), bus.attach());
        for i in 0..5 {
            tx.try_send(&frame(0x10, i)).unwrap();
        }
        assert_eq!(rx.health().rx_dropped, 3);
        assert_eq!(drain(&mut rx), [frame(0x10, 0), frame(0x10, 1)]);
        assert_eq!(rx.health().rx_frames, 2);
    }

    #[test]
    fn fault_hooks_drop_delay_corrupt_and_bus_off() {
        let bus = VirtualBus::new(16);
        let (mut tx, mut rx) = (bus.attach(), bus.attach());
        bus.drop_next(2);
        for i in 0..3 {
            tx.try_send(&frame(1, i)).unwrap();
        }
        assert_eq!(drain(&mut rx), [frame(1, 2)]);
        bus.delay_next(1, 2);
        tx.try_send(&frame(2, 0)).unwrap();
        tx.try_send(&frame(3, 0)).unwrap();
        assert_eq!(rx.try_recv().unwrap(), None);
        assert_eq!(rx.try_recv().unwrap(), None);
        assert_eq!(drain(&mut rx), [frame(2, 0), frame(3, 0)]);
        bus.corrupt_next(1, 0xFF);
        tx.try_send(&frame(4, 0x0F)).unwrap();
        assert_eq!(drain(&mut rx), [frame(4, 0xF0)]);
        bus.set_bus_off(true);
        assert_eq!(tx.try_send(&frame(5, 0)).unwrap_err().kind, BusErrorKind::BusOff);
        assert_eq!(tx.health().state, BusState::BusOff);
        bus.set_bus_off(false);
        assert_eq!(tx.try_send(&frame(5, 0)), Ok(SendOutcome::Sent));
    }

    #[test]
    fn a_dropped_port_receives_nothing_more() {
        let bus = VirtualBus::new(4);
        let mut tx = bus.attach();
        drop(bus.attach());
        let mut rx = bus.attach();
        tx.try_send(&frame(1, 1)).unwrap();
        assert_eq!(drain(&mut rx), [frame(1, 1)]);
    }

    #[test]
    fn named_buses_are_shared_within_the_process() {
        let mut a = VirtualBus::named("unit-test-named").attach();
        let mut b = VirtualBus::named("unit-test-named").attach();
        a.try_send(&frame(7, 7)).unwrap();
        assert_eq!(drain(&mut b), [frame(7, 7)]);
        assert_eq!(b.bus_name(), "unit-test-named");
    }

    #[tokio::test]
    async fn async_receive_waits_for_a_frame() {
        let bus = VirtualBus::new(4);
        let (mut tx, mut rx) = (bus.attach(), bus.attach());
        let waiter = tokio::spawn(async move { rx.recv().await.unwrap().frame });
        tokio::task::yield_now().await;
        tx.send(&frame(9, 9)).await.unwrap();
        assert_eq!(waiter.await.unwrap(), frame(9, 9));
    }
}
