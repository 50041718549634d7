"""The real piano input path (mido Backend + callback thread hand-off + port polling), through the
simulated piano backend; and python-rtmidi itself as far as a machine without ALSA allows."""

from __future__ import annotations

import asyncio
import threading

import mido
import pytest

from avantsatie.clock import MonotonicClock
from avantsatie.config import PianoConfig, PianoTwinConfig
from avantsatie.devices.piano import sim as sim_piano
from avantsatie.devices.piano.factory import mido_backend, open_piano
from avantsatie.devices.piano.midi import PianoInput, find_port, to_note_event
from avantsatie.messages import NoteEvent


class Recorder:
    def __init__(self) -> None:
        self.notes: list[NoteEvent] = []
        self.status: list[tuple[bool, str]] = []
        self.changed = asyncio.Event()

    def note(self, event: NoteEvent) -> None:
        self.notes.append(event)
        self.changed.set()

    def on_status(self, connected: bool, detail: str) -> None:
        self.status.append((connected, detail))
        self.changed.set()

    async def wait(self, predicate, timeout_s: float = 5.0) -> None:  # type: ignore[no-untyped-def]
        async with asyncio.timeout(timeout_s):
            while not predicate():
                self.changed.clear()
                await self.changed.wait()


def config(**changes: object) -> PianoConfig:
    """Clean switches unless a test asks for chatter (the twin's default bounces once per step)."""
    changes = {"sim": PianoTwinConfig(chatter_bounces=0), **changes}
    return PianoConfig(reconnect_poll_s=0.02).model_copy(update=changes)


def test_note_messages_become_events_and_velocity_zero_is_a_release() -> None:
    on = to_note_event(mido.Message("note_on", note=60, velocity=90, channel=2), 1.5)
    assert on == NoteEvent(60, 90, 3, True, 1.5)
    assert to_note_event(mido.Message("note_on", note=60, velocity=0), 0).on is False  # type: ignore[union-attr]
    assert to_note_event(mido.Message("note_off", note=60, velocity=40), 0).on is False  # type: ignore[union-attr]
    assert to_note_event(mido.Message("control_change", control=64, value=127), 0) is None


def test_port_is_found_by_pattern_case_insensitively() -> None:
    names = ["Midi Through Port-0", "FloorPiano MIDI 1 20:0"]
    assert find_port(names, "floorpiano") == "FloorPiano MIDI 1 20:0"
    assert find_port(names, "Piano.*20") == "FloorPiano MIDI 1 20:0"
    assert find_port(names, "[unbalanced") is None
    assert find_port(names, "Keystation") is None


async def test_notes_from_the_backend_thread_arrive_in_order() -> None:
    rec = Recorder()
    piano = open_piano(config(), MonotonicClock(), rec.note, rec.on_status)
    task = asyncio.create_task(piano.run())
    await rec.wait(lambda: piano.connected)

    def stomp() -> None:  # like rtmidi's C thread
        for note in range(60, 72):
            sim_piano.press(note, velocity=100)
            sim_piano.release(note)

    thread = threading.Thread(target=stomp)
    thread.start()
    thread.join()
    await rec.wait(lambda: len(rec.notes) == 24)
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    assert [(n.note, n.on) for n in rec.notes] == [(n, on) for n in range(60, 72) for on in (True, False)]
    assert rec.status[0][0] is True and "FloorPiano" in rec.status[0][1]


async def test_unplug_and_replug_reconnects_by_name_and_loses_no_note() -> None:
    rec = Recorder()
    piano = open_piano(config(), MonotonicClock(), rec.note, rec.on_status)
    task = asyncio.create_task(piano.run())
    await rec.wait(lambda: piano.connected)
    sim_piano.press(60)
    sim_piano.press(62)
    sim_piano.unplug()
    assert not sim_piano.press(64)  # the cable is out: this step makes no MIDI at all
    await rec.wait(lambda: not piano.connected)
    assert "unplugged" in rec.status[-1][1]
    sim_piano.plug()
    await rec.wait(lambda: piano.connected)
    sim_piano.press(65)
    await rec.wait(lambda: len(rec.notes) == 3)
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    assert [n.note for n in rec.notes] == [60, 62, 65]
    assert [s[0] for s in rec.status] == [True, False, True]


async def test_a_piano_that_is_not_there_is_reported_once_and_found_when_it_appears() -> None:
    sim_piano.unplug()
    rec = Recorder()
    piano = open_piano(config(), MonotonicClock(), rec.note, rec.on_status)
    task = asyncio.create_task(piano.run())
    await rec.wait(lambda: bool(rec.status))
    await asyncio.sleep(0.1)
    assert len(rec.status) == 1 and "no MIDI input matches 'FloorPiano'" in rec.status[0][1]
    sim_piano.plug()
    await rec.wait(lambda: piano.connected)
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)


async def test_the_rtmidi_backend_without_a_midi_system_reports_no_piano_instead_of_crashing() -> None:
    try:
        backend = mido_backend("mido.backends.rtmidi")
        names = backend.get_input_names()
    except OSError:
        names = None  # no ALSA sequencer here: exactly what PianoInput must survive
    if names:
        pytest.skip("this machine has real MIDI ports")
    rec = Recorder()
    piano = PianoInput(
        config(), MonotonicClock(), rec.note, rec.on_status, backend=mido_backend("mido.backends.rtmidi")
    )
    task = asyncio.create_task(piano.run())
    await rec.wait(lambda: bool(rec.status))
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    assert rec.status == [(False, "no MIDI input matches 'FloorPiano' (inputs: none)")]


class SteppedClock:
    """A clock that reads whatever the test last set (only `now()` is used by the piano input)."""

    speed = 1.0

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


async def test_a_note_is_stamped_when_it_arrives_not_when_the_loop_drains_it() -> None:
    clock = SteppedClock()
    rec = Recorder()
    piano = open_piano(config(), clock, rec.note, rec.on_status)  # type: ignore[arg-type]
    task = asyncio.create_task(piano.run())
    await rec.wait(lambda: piano.connected)
    clock.t = 1.25
    thread = threading.Thread(target=sim_piano.press, args=(60,))  # rtmidi's thread, while the loop is busy
    thread.start()
    thread.join()
    clock.t = 3.0  # the loop gets to the note only now
    await rec.wait(lambda: len(rec.notes) == 1)
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    assert rec.notes == [NoteEvent(60, 100, 1, True, 1.25)]


async def test_the_twins_mat_switches_chatter_as_the_foot_lands_and_lifts() -> None:
    rec = Recorder()
    piano = open_piano(config(sim=PianoTwinConfig()), MonotonicClock(), rec.note, rec.on_status)
    task = asyncio.create_task(piano.run())
    try:
        await rec.wait(lambda: piano.connected)
        sim_piano.press(64)
        sim_piano.release(64)
        await rec.wait(lambda: len(rec.notes) == 6)
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
    # on, off-on (landing); off, on-off (lifting): two note-ons that are no step
    assert [n.on for n in rec.notes] == [True, False, True, False, True, False]


async def test_a_re_enumeration_inside_one_poll_is_detected_and_the_port_re_opened() -> None:
    rec = Recorder()
    piano = open_piano(config(reconnect_poll_s=0.05), MonotonicClock(), rec.note, rec.on_status)
    task = asyncio.create_task(piano.run())
    try:
        await rec.wait(lambda: piano.connected)
        sim_piano.reenumerate()  # the same name, listed throughout; the open handle is dead
        assert not sim_piano.press(60) or not rec.notes  # nothing reaches the dead handle
        await rec.wait(lambda: len(rec.status) >= 3)
        assert [c for c, _ in rec.status] == [True, False, True] and "re-enumerated" in rec.status[1][1]
        sim_piano.press(62)
        await rec.wait(lambda: any(n.note == 62 for n in rec.notes))
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)


def test_alsa_tells_a_re_enumerated_device_by_its_usb_address(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from avantsatie.devices.piano.midi import alsa_port_identity

    (tmp_path / "seq").mkdir()
    (tmp_path / "card1").mkdir()
    (tmp_path / "seq" / "clients").write_text(
        'Client info\nClient   0 : "System" [Kernel]\nClient  20 : "FloorPiano" [Kernel card=1]\n'
        '  Port   0 : "FloorPiano MIDI 1" (RWeX)\n'
    )
    (tmp_path / "card1" / "usbbus").write_text("001/007\n")
    name = "FloorPiano:FloorPiano MIDI 1 20:0"
    before = alsa_port_identity(name, tmp_path)
    (tmp_path / "card1" / "usbbus").write_text("001/008\n")  # the same card, enumerated again
    assert before == (20, 1, "001/007") and alsa_port_identity(name, tmp_path) == (20, 1, "001/008")
    (tmp_path / "seq" / "clients").write_text('Client  20 : "FloorPiano" [Kernel Legacy]\n')
    assert alsa_port_identity(name, tmp_path) == (20, 1, "001/008")  # card 1's clients are 20–23
    assert alsa_port_identity("no client numbers", tmp_path) is None
    assert alsa_port_identity(name, tmp_path / "missing") is None
