"""Copying payloads in and out of iceoryx2 samples."""

import ctypes

import iceoryx2 as iox2


def copy_out(sample, cls):
    """A copy of the sample's payload as a ``cls``; the sample is released
    at once (a held sample blocks a slot of the sender)."""
    out = cls()
    ctypes.memmove(ctypes.addressof(out), sample.payload_ptr, ctypes.sizeof(cls))
    sample.delete()
    return out


def wait(listener, seconds):
    """Waits up to ``seconds`` for a wake-up on ``listener``. A signal ends
    the wait early (Python then runs its handler, e.g. KeyboardInterrupt)."""
    try:
        listener.timed_wait(iox2.Duration.from_secs_f64(max(seconds, 0.0)))
    except iox2.ListenerWaitError as e:
        if "InterruptSignal" not in str(e):
            raise
