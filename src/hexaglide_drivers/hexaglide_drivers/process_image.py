"""The process image of the master's cycle: what the drives' TPDOs last reported and what the next RPDOs carry,
in drive units, one array per object (shape (n,)), with the PDO codecs of ``drives.yaml pdo:``.

The cycle reads every received frame (:meth:`ProcessImage.receive`: TPDOs into the link buffers, the rest to
canopen), decodes the new TPDOs of each drive (:meth:`ProcessImage.decode`) and, after the command step, writes
all RPDOs (:meth:`ProcessImage.send`). The master converts to SI with its scaling (units.py).
"""
from __future__ import annotations

import struct
from typing import Callable, Sequence

import can
import numpy as np

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig
from .error_control import DriveLink
from .transport import drain

Notify = Callable[[int, bytes, float], None]


class ProcessImage:
    """TPDO values in, RPDO values out, for the drives of ``links``."""

    def __init__(self, cfg: DriveConfig, links: Sequence[DriveLink]):
        n = len(links)
        self.links = list(links)
        self.tpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.tpdo]
        self.rpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.rpdo]
        self.tpdo_names = [[e.name for e in m] for m in cfg.tpdo]
        self.rpdo_names = [[e.name for e in m] for m in cfg.rpdo]
        self.rpdo_cobs = [[co.RPDO_BASE + 0x100 * i + link.node_id for link in links] for i in range(len(cfg.rpdo))]
        self.route = {co.TPDO_BASE + 0x100 * i + link.node_id: (link, i)
                      for link in links for i in range(len(cfg.tpdo))}
        tn, rn = cfg.tpdo_names(), cfg.rpdo_names()
        self.has_velocity_actual = "velocity_actual" in tn
        self.has_torque_actual = "torque_actual" in tn
        self.has_following_error = "following_error_actual" in tn
        self.has_velocity_offset = "velocity_offset" in rn
        self.has_torque_offset = "torque_offset" in rn
        self.target_key = "target_position" if cfg.mode == "csp" else "ip_data"
        # reported by the drives (drive units)
        self.statusword = np.zeros(n, dtype=np.int64)
        self.state = [ds.UNKNOWN] * n
        self.pos = np.zeros(n, dtype=np.int64)
        self.prev_pos = np.zeros(n, dtype=np.int64)
        self.vel = np.zeros(n)
        self.torque = np.zeros(n, dtype=np.int64)
        self.fe = np.zeros(n, dtype=np.int64)
        # sent to the drives
        self.cw = np.zeros(n, dtype=np.int64)
        self.tgt = np.zeros(n, dtype=np.int64)
        self.vel_off = np.zeros(n, dtype=np.int64)
        self.trq_off = np.zeros(n, dtype=np.int64)
        self.sent = np.zeros(n, dtype=np.int64)      # the targets of the last RPDOs

    def positions_read(self, pos: np.ndarray) -> None:
        """Positions read over SDO: the cycle starts (and holds) there."""
        self.pos[:] = pos
        self.prev_pos[:] = pos
        self.sent[:] = pos

    def receive(self, bus: can.BusABC, notify: Notify) -> int:
        """Every frame received since the last cycle: TPDOs into the link buffers, the rest to ``notify``.

        Returns the number of frames read (0 for many cycles: the transport itself is gone)."""
        route = self.route
        got = 0
        for msg in drain(bus):
            got += 1
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            r = route.get(msg.arbitration_id)
            if r is not None:
                link, i = r
                link.tpdo_data[i] = bytes(msg.data)
                link.tpdo_count[i] += 1
            else:
                notify(msg.arbitration_id, msg.data, msg.timestamp)
        return got

    def decode(self, k: int, period: float) -> tuple[bool, list[str]]:
        """The new TPDOs of drive ``k`` into the image; (all of them arrived, length errors)."""
        link = self.links[k]
        got, errors = True, []
        for i, st in enumerate(self.tpdo_structs):
            c = link.tpdo_count[i]
            data = link.tpdo_data[i]
            if c == link.tpdo_seen[i] or data is None:
                got = False
                continue
            link.tpdo_seen[i] = c
            try:
                vals = st.unpack_from(data)
            except struct.error:
                errors.append(f"{link.name}: TPDO {i + 1} of {len(data)} bytes, expected {st.size} (mapping mismatch)")
                got = False
                continue
            for name, v in zip(self.tpdo_names[i], vals):
                if name == "position_actual":
                    self.prev_pos[k] = self.pos[k]
                    self.pos[k] = v
                elif name == "statusword":
                    self.statusword[k] = v
                    self.state[k] = ds.decode_state(v)
                elif name == "torque_actual":
                    self.torque[k] = v
                elif name == "velocity_actual":
                    self.vel[k] = v
                elif name == "following_error_actual":
                    self.fe[k] = v
        if got and not self.has_velocity_actual:
            self.vel[k] = (self.pos[k] - self.prev_pos[k]) / period
        return got, errors

    def send(self, bus: can.BusABC) -> None:
        """All RPDOs of all drives (raises can.CanError / OSError when the transport fails)."""
        values = {"controlword": self.cw, self.target_key: self.tgt, "velocity_offset": self.vel_off,
                  "torque_offset": self.trq_off}
        send = bus.send
        try:
            for i, st in enumerate(self.rpdo_structs):
                cols = [values[nm] for nm in self.rpdo_names[i]]
                for k, cob in enumerate(self.rpdo_cobs[i]):
                    send(can.Message(arbitration_id=cob, is_extended_id=False,
                                     data=st.pack(*[int(c[k]) for c in cols])))
        finally:
            self.sent[:] = self.tgt
