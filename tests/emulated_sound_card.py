"""The shaker plant as a JACK client: what a sound-card DAQ would drive and hear (test code only).

Real: JACK (jackd2 with its dummy driver: the period clock, no sound hardware), PortAudio's
JACK host API and ``sounddevice`` in the process under test. Emulated: the rig behind the line
output and input: this client's ``drive`` input is the power amplifier, its ``accel0`` and
``accel1`` outputs the two accelerometers (AC coupled, like a line input), computed by the
simulated plant's physics (``shaker_bridge.backends.sim``) sample by sample on JACK's clock.

``python tests/emulated_sound_card.py --server NAME`` prints ``ready`` once its ports exist
and runs until SIGINT/SIGTERM. Digital full scale stands for ``--output-full-scale-v`` at
the output and ``--input-full-scale-v`` at the input (the backend's settings).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

import numpy as np

CLIENT = "plant"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", required=True, help="JACK server name")
    parser.add_argument("--seed", type=int, default=0, help="the plant's seed (its sensors' sensitivities)")
    parser.add_argument("--output-full-scale-v", type=float, default=2.0)
    parser.add_argument("--input-full-scale-v", type=float, default=5.0)
    args = parser.parse_args(argv)
    import jack
    from shaker_bridge.backends.sim import SimBackend, SimPlant

    client = jack.Client(CLIENT, servername=args.server, no_start_server=True)
    rate = float(client.samplerate)
    plant = SimBackend(sample_rate_hz=rate, block_s=32.0 / rate, latency_blocks=0, seed=args.seed,
                       ai_range_v=100.0, plant=SimPlant())
    dc = np.asarray(plant.plant.dc_offset_v)
    drive_in = client.inports.register("drive")
    sensors_out = [client.outports.register(f"accel{k}") for k in range(2)]
    clocked = [0]
    errors: list[str] = []

    @client.set_process_callback
    def process(frames: int) -> None:
        try:
            t = (clocked[0] + np.arange(frames)) / rate
            drive_v = drive_in.get_array().astype(np.float64) * args.output_full_scale_v
            sensors_v, _truth = plant.plant_response(t, drive_v)
            for k, port in enumerate(sensors_out):
                port.get_array()[:] = (sensors_v[k] - dc[k]) / args.input_full_scale_v
            clocked[0] += frames
        except Exception as exc:  # never raise into JACK's thread; reported at exit
            errors.append(f"{type(exc).__name__}: {exc}")
            raise jack.CallbackExit from exc

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with client:
        print("ready", flush=True)
        while not stop.wait(0.2):
            pass
    for error in errors[:5]:
        print(f"plant error: {error}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
