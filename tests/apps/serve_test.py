"""`metabeam serve` over loopback: the JSON API against the command line's own results, bad
requests answered with 400 while the server keeps serving, concurrent clients, and a bounded
server that stops by itself.

    serve_test.py METABEAM_CLI SOURCE_DIR
"""

import concurrent.futures
import csv
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

CLI, ROOT = sys.argv[1], sys.argv[2]
IDEAL_PROJECT = f"""[plant]
file = "{os.path.join(ROOT, "examples", "ideal_plant.json")}"
[analysis]
points = 600
"""


class Server:
    """A bounded `metabeam serve` on 127.0.0.1 and a free port."""

    def __init__(self, project, max_requests=200, max_seconds=60, env=None):
        self.proc = subprocess.Popen(
            [CLI, "serve", project, "--port", "0", "--max-requests", str(max_requests),
             "--max-seconds", str(max_seconds)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        line = self.proc.stdout.readline()
        if not line.startswith("serving"):
            raise RuntimeError(f"no URL from metabeam serve: {line!r} {self.proc.stderr.read()}")
        self.url = line.split()[1]

    def get(self, path):
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=30) as r:
            return r.status, json.loads(r.read())

    def post(self, path, body, raw=False):
        data = body if raw else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path.lstrip("/"), data=data, method="POST",
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                text = r.read()
                return r.status, (json.loads(text) if r.headers.get_content_type() ==
                                  "application/json" else text.decode())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(timeout=30)
        self.proc.stdout.close()
        self.proc.stderr.close()


class ServeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        cls.project = os.path.join(cls.dir.name, "ideal.toml")
        with open(cls.project, "w", encoding="utf-8") as f:
            f.write(IDEAL_PROJECT)
        cls.server = Server(cls.project)

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.dir.cleanup()

    def test_the_curve_and_verdict_are_the_commands(self):
        status, j = self.server.post("/api/evaluate", {"fc_hz": 500, "zeta": 0.1, "gain": 4})
        self.assertEqual(status, 200)
        out = os.path.join(self.dir.name, "t.csv")
        r = subprocess.run([CLI, "transmissibility", "--plant",
                            os.path.join(ROOT, "examples", "ideal_plant.json"), "--f-hz",
                            "1:2000:600", "--log", "--gain", "4", "--zeta", "0.1", "--fc-hz", "500",
                            "--out", out], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out, encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), len(j["f_hz"]))
        for row, f_hz, closed in zip(rows, j["f_hz"], j["closed_db"]):
            self.assertAlmostEqual(float(row["f_hz"]), f_hz, delta=1e-12 * f_hz)
            ref = 20 * math.log10(abs(complex(float(row["cl_re"]), float(row["cl_im"]))))
            # The CSV keeps 17 significant digits: equal to 1e-12 relative in the ratio.
            self.assertLess(abs(closed - ref), 8.7e-12 * max(1.0, abs(ref)))
        js = os.path.join(self.dir.name, "s.json")
        r = subprocess.run([CLI, "stability", "--plant", os.path.join(ROOT, "examples",
                                                                      "ideal_plant.json"),
                            "--gain", "4", "--zeta", "0.1", "--fc-hz", "500", "--json", js],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(js, encoding="utf-8") as f:
            stability = json.load(f)
        self.assertEqual(j["stable"], stability["stable"])
        # Equal to the search's tolerance (1e-10 relative at each end): the server reuses a
        # limit found for these gains' direction by an earlier request (gain 1 in
        # test_bad_requests_...), scaled, where the command searches afresh.
        self.assertLess(abs(j["gain_limit"] - stability["gain_scale_limit"]),
                        2e-10 * stability["gain_scale_limit"])

    def test_bad_requests_get_400_and_the_server_keeps_serving(self):
        bad = [
            (b"{not json", "not valid JSON"),
            (json.dumps({"zeta": 0.1, "gain": 1}).encode(), "fc_hz is missing"),
            (json.dumps({"fc_hz": "x", "zeta": 0.1, "gain": 1}).encode(), "fc_hz must be a number"),
            (json.dumps({"fc_hz": 500, "zeta": 0.1, "gain": [1, 2]}).encode(), "one per cell"),
            (json.dumps({"fc_hz": 500, "zeta": 0.1, "gain": 1,
                         "f_hz": [1, 2000, 1e9]}).encode(), "number of points"),
            (b'{"fc_hz": NaN, "zeta": 0.1, "gain": 1}', "not valid JSON"),
            (b" " * (2 << 20), "too large"),
            # Nested 60000 deep (120 kB): refused while parsing, never walked recursively.
            (b"[" * 60000 + b"]" * 60000, "nests deeper than 16 levels"),
            (b'{"fc_hz": 1e400, "zeta": 0.1, "gain": 1}', "not valid JSON"),
            (json.dumps({"fc_hz": 1e308, "zeta": 0.1, "gain": 1}).encode(),
             "fc_hz must be in [0.001, 1e+07] Hz; got 1e+308"),
            (json.dumps({"fc_hz": 500, "zeta": 1e-300, "gain": 1}).encode(), "zeta must be in"),
        ]
        for body, message in bad:
            for path in ("/api/evaluate", "/api/export"):
                status, j = self.server.post(path, body, raw=True)
                self.assertEqual(status, 400, body[:40])
                self.assertIn(message, j["error"])
            ok, good = self.server.post("/api/evaluate", {"fc_hz": 500, "zeta": 0.1, "gain": 1})
            self.assertEqual(ok, 200)
            self.assertTrue(good["stable"])
        # A path with another method: 405, saying which one it takes.
        req = urllib.request.Request(self.server.url + "api/evaluate", method="GET")
        with self.assertRaises(urllib.error.HTTPError) as caught:
            urllib.request.urlopen(req, timeout=30)
        self.assertEqual(caught.exception.code, 405)
        self.assertIn("takes POST", json.loads(caught.exception.read())["error"])
        # An f_c off the grid is a valid setting: evaluated, with no band to measure.
        status, j = self.server.post("/api/evaluate", {"fc_hz": 3000, "zeta": 0.1, "gain": 1})
        self.assertEqual(status, 200)
        self.assertTrue(j["stable"])
        self.assertIsNone(j["metrics"])
        self.assertIn("no band", j["metrics_note"])

    def test_concurrent_clients_get_their_own_answers(self):
        gains = [0.5 + 0.25 * k for k in range(12)]
        alone = {g: self.server.post("/api/evaluate", {"fc_hz": 300, "zeta": 0.2, "gain": g})[1]
                 for g in gains}
        with concurrent.futures.ThreadPoolExecutor(4) as pool:
            together = list(pool.map(lambda g: self.server.post(
                "/api/evaluate", {"fc_hz": 300, "zeta": 0.2, "gain": g})[1], gains))
        for g, j in zip(gains, together):
            self.assertEqual(j, alone[g])

    def test_the_project_and_the_export(self):
        status, p = self.server.get("/api/project")
        self.assertEqual(status, 200)
        self.assertEqual(p["plant"]["cells"], 7)
        status, text = self.server.post("/api/export", {"fc_hz": 500, "zeta": 0.1, "gain": 4,
                                                        "format": "c-header"})
        self.assertEqual(status, 200)
        self.assertIn("#define", text)
        status, j = self.server.post("/api/export", {"fc_hz": 500, "zeta": 0.1, "gain": 4,
                                                     "format": "xml"})
        self.assertEqual(status, 400)
        self.assertIn("format", j["error"])


def rss_kib(pid):
    """The resident set of a process, KiB (Linux /proc)."""
    with open(f"/proc/{pid}/status", encoding="utf-8") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


class LoadTest(unittest.TestCase):
    def test_a_thousand_requests_then_stop_without_failures_or_memory_growth(self):
        # A server bounded to 100 warm-up requests and 1000 more: a gain drag with an f_c change
        # every 50 requests (so the limit is searched afresh too), from 2 clients. Every answer
        # must be 200, the resident memory after the load within 10 % of that after the
        # warm-up, the whole load well inside 60 s, and the server must then stop by itself.
        warm, load = 100, 1000
        with tempfile.TemporaryDirectory() as d:
            project = os.path.join(d, "ideal.toml")
            with open(project, "w", encoding="utf-8") as f:
                f.write(IDEAL_PROJECT)
            # Under AddressSanitizer freed memory is held in a quarantine (256 MB by default)
            # that the resident set would measure instead of the server: it is turned off
            # (the option is ignored by a build without the sanitizer).
            env = dict(os.environ)
            env["ASAN_OPTIONS"] = ":".join(
                o for o in (os.environ.get("ASAN_OPTIONS", ""), "quarantine_size_mb=0") if o)
            s = Server(project, max_requests=warm + load, max_seconds=120, env=env)

            def body(i):
                return {"fc_hz": 400 + 10 * (i // 50 % 10), "zeta": 0.1,
                        "gain": 1.0 + 0.002 * (i % 50)}

            for i in range(warm):
                self.assertEqual(s.post("/api/evaluate", body(i))[0], 200)
            before = rss_kib(s.proc.pid)
            start = time.monotonic()
            with concurrent.futures.ThreadPoolExecutor(2) as pool:
                statuses = list(pool.map(lambda i: s.post("/api/evaluate", body(i))[0],
                                         range(warm, warm + load - 1)))
            after = rss_kib(s.proc.pid)
            # The last request ends the server's life.
            statuses.append(s.post("/api/evaluate", body(warm + load))[0])
            seconds = time.monotonic() - start
            self.assertEqual(statuses.count(200), load)
            self.assertLess(seconds, 60.0)
            self.assertLess(after, 1.10 * before, f"RSS {before} KiB then {after} KiB")
            self.assertEqual(s.proc.wait(timeout=30), 0)
            self.assertIn(f"stopped     after {warm + load} requests", s.proc.stdout.read())
            s.close()


class BoundedServerTest(unittest.TestCase):
    def test_it_stops_by_itself_after_its_requests_and_binds_to_loopback(self):
        with tempfile.TemporaryDirectory() as d:
            project = os.path.join(d, "ideal.toml")
            with open(project, "w", encoding="utf-8") as f:
                f.write(IDEAL_PROJECT)
            s = Server(project, max_requests=2, max_seconds=60)
            self.assertTrue(s.url.startswith("http://127.0.0.1:"))
            port = int(s.url.rsplit(":", 1)[1].strip("/"))
            # Bound to 127.0.0.1 alone: another address of this machine does not answer, be it
            # 127.0.0.2 (loopback too, but not the bound address) or a non-loopback one.
            others = ["127.0.0.2"]
            try:
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
                    u.connect(("192.0.2.1", 9))  # no packet is sent: this only picks a route
                    if not u.getsockname()[0].startswith("127."):
                        others.append(u.getsockname()[0])
            except OSError:
                pass  # no route off the machine
            for address in others:
                with self.assertRaises(OSError, msg=address):
                    socket.create_connection((address, port), timeout=5).close()
            # The kernel's table of listening sockets agrees: 127.0.0.1 only.
            with open("/proc/net/tcp", encoding="utf-8") as f:
                listening = [line.split()[1] for line in f.readlines()[1:]
                             if line.split()[3] == "0A" and
                             int(line.split()[1].split(":")[1], 16) == port]
            self.assertEqual(listening, [f"0100007F:{port:04X}"])
            s.get("/api/project")
            s.get("/api/project")
            self.assertEqual(s.proc.wait(timeout=30), 0)
            self.assertIn("stopped", s.proc.stdout.read())
            s.close()
            # SIGINT and SIGTERM stop it cleanly: exit 0, and the line that says why.
            for sig, name in ((signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")):
                s = Server(project, max_requests=0, max_seconds=60)
                self.assertEqual(s.get("/api/project")[0], 200)
                s.proc.send_signal(sig)
                self.assertEqual(s.proc.wait(timeout=30), 0)
                self.assertIn(f"stopped     after 1 requests ({name})", s.proc.stdout.read())
                s.close()
            start = time.monotonic()
            s = Server(project, max_requests=0, max_seconds=1)
            self.assertEqual(s.proc.wait(timeout=30), 0)
            self.assertLess(time.monotonic() - start, 20)
            s.close()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
