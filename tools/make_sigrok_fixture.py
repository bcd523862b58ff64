#!/usr/bin/env python3
"""Write the sigrok session fixture tests/fixtures/sigrok/two-channels.sr and the values it holds.

sigrok-cli is not installed where tprf is developed, so the fixture is written from the session
format as libsigrok's srzip output module lays it out: a zip (deflated, as libzip writes it) of
`version` ("2"), `metadata` (GLib key file) and per analog channel float32 little-endian sample
chunks `analog-1-N-K`, N counting on after the logic probes. This one has 4 logic probes (so
the analog channels are analog5 and analog6), the first channel split over two chunks, and
`two-channels.expected.json` with every sample as the float32 value it holds.

Run from the repository root: python3 tools/make_sigrok_fixture.py
"""
import json
import math
import struct
import zipfile

OUT = "tests/fixtures/sigrok/two-channels.sr"
EXPECTED = "tests/fixtures/sigrok/two-channels.expected.json"
POINTS = 200


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


ch1 = [f32(0.001 * math.exp(-((i - 60) / 8.0) ** 2) + 1e-5 * (i % 7)) for i in range(POINTS)]
ch2 = [f32(-0.25 + 0.0005 * i) for i in range(POINTS)]

metadata = (
    "[global]\n"
    "sigrok version=0.6.0-git\n"
    "\n"
    "[device 1]\n"
    "capturefile=logic-1\n"
    "total probes=4\n"
    "samplerate=1 GHz\n"
    "total analog=2\n"
    "probe1=D0\n"
    "probe2=D1\n"
    "probe3=D2\n"
    "probe4=D3\n"
    "analog5=CH1\n"
    "analog6=CH2\n"
    "unitsize=1\n"
)


def chunk(values):
    return b"".join(struct.pack("<f", v) for v in values)


with zipfile.ZipFile(OUT, "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("version", "2")
    z.writestr("metadata", metadata)
    z.writestr("logic-1-1", bytes(POINTS))
    z.writestr("analog-1-5-1", chunk(ch1[:120]))
    z.writestr("analog-1-5-2", chunk(ch1[120:]))
    z.writestr("analog-1-6-1", chunk(ch2))

with open(EXPECTED, "w") as f:
    json.dump({"samplerate_hz": 1e9, "channels": {"CH1": ch1, "CH2": ch2}}, f)
    f.write("\n")
print(f"wrote {OUT} and {EXPECTED}")
