"""The real-time core: everything that runs per control tick (1 kHz).

Validate at construction / reset, never per tick; no allocation in ``update``.
"""

from gbmpc.realtime.protocol import Controller

__all__ = ["Controller"]
