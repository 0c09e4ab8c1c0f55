# What the Blender suites (blender_test.py, dcc_order_test.py) share: their
# arguments, running skinfit and other commands, files, and the runner with
# its rule for skipped tests.

import json
import os
import shutil
import subprocess
import sys
import time
import unittest

import numpy as np

ARGS = {}  # --skinfit, --fixtures, --work (absolute paths)


def run(cmd, expect=0):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if expect is not None and p.returncode != expect:
        raise AssertionError('%s: exit %d, expected %d\nstdout:\n%s\nstderr:\n%s' %
                             (' '.join(cmd), p.returncode, expect, p.stdout[-3000:], p.stderr[-3000:]))
    return p


def work(*parts):
    path = os.path.join(ARGS['work'], *parts)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    return path


def skinfit(*args, expect=0):
    return run([ARGS['skinfit']] + list(args), expect)


def write_manifest(path, manifest):
    with open(path, 'w') as f:
        json.dump(manifest, f, indent=1)
    return path


def load_obj(path):
    with open(path) as f:
        return np.array([[float(x) for x in line.split()[1:4]] for line in f if line.startswith('v ')])


def main(name, case):
    """Runs the unittest case `case` with the arguments after '--'; exits 0 when every test passed, 1 when
    one failed or (SKINFIT_REQUIRE_TOOLS=1) skipped, 2 when an argument is missing."""
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    for key, value in zip(argv[0::2], argv[1::2]):
        ARGS[key.lstrip('-')] = os.path.abspath(value)
    missing = [k for k in ('skinfit', 'fixtures', 'work') if k not in ARGS]
    if missing:
        print('%s: missing --%s' % (name, ', --'.join(missing)), file=sys.stderr)
        os._exit(2)
    shutil.rmtree(ARGS['work'], ignore_errors=True)
    t0 = time.time()
    suite = unittest.defaultTestLoader.loadTestsFromTestCase(case)
    result = unittest.TextTestRunner(stream=sys.stdout, verbosity=2).run(suite)
    print('%s: %.1f s' % (name, time.time() - t0))
    sys.stdout.flush()
    if result.skipped and os.environ.get('SKINFIT_REQUIRE_TOOLS') == '1':
        print('%s: %d tests skipped where every tool is required (SKINFIT_REQUIRE_TOOLS=1)' %
              (name, len(result.skipped)))
        os._exit(1)
    os._exit(0 if result.wasSuccessful() else 1)
