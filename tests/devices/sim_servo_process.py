"""Simulated servos in a process of their own, so they outlive the program that drives them.

    python tests/devices/sim_servo_process.py

Serves the shipped config's servos on a pty and prints `PORT <path>`. Commands, one per line on stdin:
`stall` stops reading the port and fills its input queue (a bus that takes no more bytes: the driving
program's writes block), then prints STALLED; `resume` reads again (prints RESUMED); `state` prints one
JSON line (torque per servo, corrupt packets seen). Ends at EOF.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys

from avantsatie.clock import MonotonicClock
from avantsatie.config import load_config
from avantsatie.devices.servos.sim import SimServoBus


def fill(fd: int) -> int:
    """Write zero bytes into the pty's slave→master queue until it is full; how many."""
    os.set_blocking(fd, False)
    total = 0
    try:
        while True:
            total += os.write(fd, bytes(4096))
    except BlockingIOError:
        pass
    try:  # top up byte by byte: not one more fits afterwards
        while True:
            total += os.write(fd, b"\x00")
    except BlockingIOError:
        return total


async def main() -> None:
    config = load_config()
    sim = SimServoBus.from_config(config.servos, config.robot.joints, MonotonicClock())
    sim.start()
    loop = asyncio.get_running_loop()
    master, slave = sim.pty.fds
    print(f"PORT {sim.port_name}", flush=True)
    reader = asyncio.StreamReader()
    await loop.connect_read_pipe(lambda: asyncio.StreamReaderProtocol(reader), sys.stdin)
    while line := (await reader.readline()).decode().split():
        if line[0] == "stall":
            loop.remove_reader(master)
            fill(slave)
            print("STALLED", flush=True)
        elif line[0] == "resume":
            loop.add_reader(master, sim.pty.read_now)
            print("RESUMED", flush=True)
        elif line[0] == "state":
            state = {"torque_on": list(sim.torque_on), "corrupt_packets": sim.corrupt_packets}
            print(json.dumps(state), flush=True)
    sim.close()


if __name__ == "__main__":
    asyncio.run(main())
