//! Receive cost of the SocketCAN transport against can-utils `candump`, on the same traffic in
//! one run: `cangen` floods vcan0 while `candump` (writing to /dev/null) and this process (the
//! transport's async receive) both read every frame. Reports frames per second and CPU time per
//! frame for each, and their ratio. Needs vcan0 and can-utils; where the kernel has no CAN run it
//! in the VM: `scripts/bench-vcan`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hilbridge::transport::socketcan::{SocketCanOptions, SocketCanTransport};
use hilbridge::transport::{AsyncCanTransport, CanTransport};

const FRAMES: u64 = 100_000;

fn cpu_time(who: libc::c_int) -> Duration {
    // SAFETY: getrusage writes into the zeroed struct we own.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(who, &mut usage) };
    let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

fn main() {
    if !std::path::Path::new("/sys/class/net/vcan0").exists() {
        println!("vcan_receive: no vcan0 here; run scripts/bench-vcan (skipped)");
        return;
    }
    let options = SocketCanOptions {
        receive_buffer_bytes: Some(32 << 20),
        filters: vec![(0x123, 0x7FF)],
        ..Default::default()
    };
    let mut transport = SocketCanTransport::open("vcan0", &options).expect("open vcan0");
    let mut candump = Command::new("candump")
        .args(["-r", "33554432", "-n", &FRAMES.to_string(), "vcan0,123:7FF"])
        .stdout(Stdio::null())
        .spawn()
        .expect("candump runs");
    std::thread::sleep(Duration::from_secs(2));
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let mut cangen = Command::new("cangen")
        .args(["vcan0", "-g", "0", "-p", "10", "-n", &FRAMES.to_string(), "-I", "123", "-L", "8", "-D", "i"])
        .spawn()
        .expect("cangen runs");
    let (own_cpu_before, started) = (cpu_time(libc::RUSAGE_SELF), Instant::now());
    let received = runtime.block_on(async {
        let mut count = 0u64;
        while count < FRAMES {
            if tokio::time::timeout(Duration::from_secs(60), transport.recv()).await.is_err() {
                break;
            }
            count += 1;
        }
        count
    });
    let (own_wall, own_cpu) = (started.elapsed(), cpu_time(libc::RUSAGE_SELF) - own_cpu_before);
    assert!(cangen.wait().unwrap().success());
    let children_before = cpu_time(libc::RUSAGE_CHILDREN);
    assert!(candump.wait().unwrap().success());
    let candump_cpu = cpu_time(libc::RUSAGE_CHILDREN) - children_before;
    let per_frame = |cpu: Duration| cpu.as_nanos() as f64 / FRAMES as f64;
    println!(
        "frames: {received} of {FRAMES} received by the transport, dropped {}",
        transport.health().rx_dropped
    );
    println!(
        "transport: {:.0} frames/s over the flood, {:.0} ns CPU per frame",
        received as f64 / own_wall.as_secs_f64(),
        per_frame(own_cpu)
    );
    println!("candump > /dev/null: {:.0} ns CPU per frame", per_frame(candump_cpu));
    println!("ratio transport/candump CPU per frame: {:.2}", per_frame(own_cpu) / per_frame(candump_cpu));
}
