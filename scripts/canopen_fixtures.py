"""A python-canopen `LocalNode` with what a device's firmware adds to it, for the interop
scripts (python-canopen-rig.py, python-canopen-vendor-drive.py): the boot-up after a reset
(CiA 301: then pre-operational; python-canopen's NMT slave stays in INITIALISING), TPDOs built on
each SYNC from the mapping the master wrote into the node's own dictionary, RPDOs applied by
theirs, and a CiA 402 drive's power state machine with its position following the target with a
first-order lag. The dictionary is the caller's: built in code, or read from an EDS."""

import struct
import threading
import time

LAG_S = 0.02
STARTED = time.monotonic()


class Fixture:
    """A LocalNode and what a device's firmware adds to it."""

    def __init__(self, network, node_id, od, drive, period_s, home=0):
        self.id = node_id
        self.period_s = period_s
        self.network = network
        self.node = network.create_node(node_id, od)
        self.pdos = [n for n in range(4) if 0x1400 + n in od and 0x1800 + n in od]
        self.drive = drive
        self.lock = threading.Lock()
        self.position = float(home)
        self.fault = False
        self.last_controlword = 0
        self.received = []  # (time, controlword, target) of each RPDO of a drive
        self.history = []  # (time, controlword, statusword) at each change, for a failure's message
        self.nmt_seen = []
        network.subscribe(0x000, self.on_nmt)
        network.subscribe(0x080, self.on_sync)
        for n in range(4):
            network.subscribe(0x200 + 0x100 * n + node_id, self.on_rpdo)

    def get(self, index, subindex, fmt):
        return struct.unpack(fmt, self.node.get_data(index, subindex, check_readable=False))[0]

    def put(self, index, subindex, fmt, value):
        self.node.set_data(index, subindex, struct.pack(fmt, value), check_writable=False)

    def on_nmt(self, can_id, data, timestamp):
        command, node = data[0], data[1]
        if node not in (0, self.id):
            return
        self.nmt_seen.append(command)
        if command in (0x81, 0x82):
            # CiA 301: a node initialises after a reset, announces it by boot-up and enters
            # pre-operational (python-canopen's NMT slave stays in INITIALISING).
            self.node.nmt.send_command(0x82)
            self.node.nmt.send_command(0x80)

    def mapped(self, mapping):
        entries = [self.get(mapping, sub, "<I") for sub in range(1, self.get(mapping, 0, "<B") + 1)]
        return [(e >> 16, (e >> 8) & 0xFF, e & 0xFF) for e in entries]

    def on_sync(self, can_id, data, timestamp):
        if self.node.nmt.state != "OPERATIONAL":
            return
        with self.lock:
            if self.drive:
                self.follow()
            for n in self.pdos:
                cob = self.get(0x1800 + n, 1, "<I")
                if cob & 0x80000000 or self.get(0x1800 + n, 2, "<B") != 1:
                    continue
                packed, at = 0, 0
                for index, sub, bits in self.mapped(0x1A00 + n):
                    raw = int.from_bytes(self.node.get_data(index, sub, check_readable=False), "little")
                    packed |= (raw & ((1 << bits) - 1)) << at
                    at += bits
                self.network.send_message(cob & 0x7FF, packed.to_bytes((at + 7) // 8, "little"))

    def on_rpdo(self, can_id, data, timestamp):
        if self.node.nmt.state != "OPERATIONAL":
            return
        with self.lock:
            for n in self.pdos:
                cob = self.get(0x1400 + n, 1, "<I")
                if cob & 0x80000000 or cob & 0x7FF != can_id:
                    continue
                packed, at = int.from_bytes(bytes(data), "little"), 0
                for index, sub, bits in self.mapped(0x1600 + n):
                    value = (packed >> at) & ((1 << bits) - 1)
                    self.node.set_data(index, sub, value.to_bytes(bits // 8, "little"), check_writable=False)
                    at += bits
            if self.drive:
                self.received.append((time.monotonic(), self.get(0x6040, 0, "<H"), self.get(0x607A, 0, "<i")))

    def follow(self):
        controlword = self.get(0x6040, 0, "<H")
        status = self.get(0x6041, 0, "<H")
        state = status & 0x6F
        if self.fault:
            rising = controlword & 0x80 and not self.last_controlword & 0x80
            new = 0x0040 if rising else 0x0008
            self.fault = not rising
        elif controlword & 0x8F in (0x00, 0x01):
            new = 0x0040
        else:
            new = {
                (0x40, 0x06): 0x21, (0x60, 0x06): 0x21, (0x21, 0x07): 0x23, (0x23, 0x0F): 0x27,
                (0x27, 0x07): 0x23, (0x27, 0x06): 0x21, (0x23, 0x06): 0x21,
                (0x27, 0x02): 0x07, (0x27, 0x03): 0x07, (0x27, 0x0B): 0x07,
            }.get((state, controlword & 0x8F), 0x0407 if state == 0x07 else status & ~0x0400)
        self.last_controlword = controlword
        if new & 0x6F == 0x27:
            target = self.get(0x607A, 0, "<i")
            self.position += (target - self.position) * min(1.0, self.period_s / LAG_S)
        self.put(0x6041, 0, "<H", new)
        self.put(0x6064, 0, "<i", round(self.position))
        if not self.history or self.history[-1][1:] != (controlword, new):
            self.history.append((round(time.monotonic() - STARTED, 2), controlword, new))

    def enabled(self):
        return self.get(0x6041, 0, "<H") & 0x6F == 0x27
