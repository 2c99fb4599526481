"""The runner the interop scripts share: each check returns what it verified or raises; one
line per check, then a cargo-style "test result:" line that scripts/test sums."""

import sys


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
