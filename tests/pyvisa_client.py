"""A third-party SCPI client against `tprf mock-scope`: pyvisa with the pyvisa-py backend reads
*IDN? and one waveform from a Rigol-dialect mock, and prints what it got as JSON.

Usage: python3 tests/pyvisa_client.py PORT_OR_RESOURCE: a port is the mock's raw SCPI socket on
loopback; anything else is a VISA resource string (the mock's VXI-11 or HiSLIP server). Exits 77 when pyvisa cannot be imported (the Rust test then fails, saying so)."""

import hashlib
import json
import sys

try:
    import pyvisa
except ImportError as error:  # the Rust test fails with this message
    print(f"cannot import pyvisa ({error}); pip install pyvisa pyvisa-py")
    sys.exit(77)


def main(target):
    manager = pyvisa.ResourceManager("@py")
    resource = f"TCPIP0::127.0.0.1::{target}::SOCKET" if target.isdigit() else target
    scope = manager.open_resource(
        resource,
        read_termination="\n",
        write_termination="\n",
        timeout=10000,
    )
    identity = scope.query("*IDN?").strip()
    # 0.5 ms/div: 6 ms at 1 GSa/s, more than the 300 000-point memory holds, so the record
    # is the whole memory (at 5 ns/div a DS1054Z records 60 points).
    scope.write(":TIM:MAIN:SCAL 0.0005")
    scope.write(":SING")
    for _ in range(1000):
        if scope.query(":TRIG:STAT?").strip() == "STOP":
            break
    else:
        raise SystemExit("the scope never stopped after :SING")
    scope.write(":WAV:SOUR CHAN1")
    scope.write(":WAV:MODE RAW")
    scope.write(":WAV:FORM BYTE")
    fields = scope.query(":WAV:PRE?").split(",")
    points = int(fields[2])
    x_increment, x_origin, x_reference = (float(f) for f in fields[4:7])
    y_increment, y_origin, y_reference = (float(f) for f in fields[7:10])
    codes = bytearray()
    start = 1
    while start <= points:
        stop = min(points, start + 250000 - 1)
        scope.write(f":WAV:STAR {start}")
        scope.write(f":WAV:STOP {stop}")
        codes += bytes(scope.query_binary_values(":WAV:DATA?", datatype="B", container=bytearray))
        start = stop + 1
    volts = [(c - y_origin - y_reference) * y_increment for c in codes]
    peak = max(range(len(volts)), key=volts.__getitem__)
    print(json.dumps({
        "identity": identity,
        "points": points,
        "received": len(codes),
        "sha256": hashlib.sha256(codes).hexdigest(),
        "peak_v": volts[peak],
        "peak_time_s": x_origin + (peak - x_reference) * x_increment,
    }))
    scope.close()


if __name__ == "__main__":
    main(sys.argv[1])
