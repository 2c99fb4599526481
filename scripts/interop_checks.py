"""What the interop scripts share: the runner (each check returns what it verified or raises;
one line per check, then a cargo-style "test result:" line that scripts/test sums), a free
loopback port, a recording's `cycles.bin` read, and the python-canopen object-dictionary entry
their nodes are built of."""

import json
import socket
import sys


def read_cycles_file(path):
    """A recording's `cycles.bin`: its header (one JSON line after the magic), its columns, and
    the rows' bytes (little-endian f64, one row per cycle)."""
    with open(path, "rb") as f:
        assert f.readline().decode().strip() == "hilbridge cycles 1"
        header = json.loads(f.readline())
        data = f.read()
    return header, header["layout"]["columns"], data


def free_port(kind=socket.SOCK_DGRAM):
    """A port on 127.0.0.1 free just now (UDP unless `kind` says TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def od_variable(name, index, data_type, value, subindex=0, access="rw"):
    """A python-canopen dictionary variable with its default value and access."""
    from canopen.objectdictionary import ODVariable

    var = ODVariable(name, index, subindex)
    var.data_type = data_type
    var.default = value
    var.access_type = access
    return var


def run(checks, *args):
    """Runs every check with `args`, prints the results, and exits 1 if any failed."""
    failed = 0
    for check in checks:
        try:
            print(f"ok      {check(*args)}", flush=True)
        except Exception as error:  # a check's failure of any kind is reported, not raised
            failed += 1
            print(f"FAILED  {check.__name__}: {error!r}", flush=True)
    print(f"test result: {'ok' if failed == 0 else 'FAILED'}. {len(checks) - failed} passed; {failed} failed; 0 ignored")
    return 1 if failed else 0
