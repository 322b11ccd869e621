"""A small Foxglove WebSocket client written against the protocol (subprotocol ``foxglove.sdk.v1``), for tests.

JSON text frames: serverInfo, advertise, status, parameterValues, advertiseServices,
serviceCallFailure (server) and subscribe, getParameters, setParameters (client).
Binary frames, little-endian, first byte the opcode: server 1 message data (u32
subscription id, u64 log time, payload), 2 time (u64), 3 service call response (u32
service id, u32 call id, u32 encoding length, encoding, payload), 5 playback state
(u8 status, u64 current time, f32 speed, u8 did_seek, u32 id length, id); client 2
service call request (same layout as the response), 3 playback control request (u8
command 0 play / 1 pause, f32 speed, u8 had_seek, u64 seek time, u32 id length, id).
"""

from __future__ import annotations

import asyncio
import json
import struct
import time
from dataclasses import dataclass, field

import websockets

SUBPROTOCOL = "foxglove.sdk.v1"


@dataclass
class Received:
    """Everything the server sent, sorted by kind."""

    server_info: dict | None = None
    channels: dict[int, dict] = field(default_factory=dict)  # channel id -> advertised channel
    services: dict[str, dict] = field(default_factory=dict)  # name -> advertised service
    statuses: list[dict] = field(default_factory=list)
    parameter_values: list[dict] = field(default_factory=list)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (subscription id, log time ns, data)
    times_ns: list[int] = field(default_factory=list)
    service_responses: list[tuple[int, bytes]] = field(default_factory=list)  # (call id, payload)
    service_failures: list[dict] = field(default_factory=list)
    playback_states: list[dict] = field(default_factory=list)


class FoxgloveClient:
    """One connection; ``pump`` reads frames into ``received`` until a condition holds or time runs out."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.ws = None
        self.received = Received()
        self._next_sub = 1

    async def __aenter__(self) -> FoxgloveClient:
        self.ws = await websockets.connect(self.url, subprotocols=[SUBPROTOCOL], max_size=None)
        return self

    async def __aexit__(self, *exc) -> None:
        await self.ws.close()

    def _take(self, frame: str | bytes) -> None:
        r = self.received
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                r.server_info = msg
            elif op == "advertise":
                r.channels.update({c["id"]: c for c in msg["channels"]})
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    r.channels.pop(cid, None)
            elif op == "advertiseServices":
                r.services.update({s["name"]: s for s in msg["services"]})
            elif op == "status":
                r.statuses.append(msg)
            elif op == "parameterValues":
                r.parameter_values.append(msg)
            elif op == "serviceCallFailure":
                r.service_failures.append(msg)
            return
        op = frame[0]
        if op == 1:
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            r.messages.append((sub, log_time, bytes(frame[13:])))
        elif op == 2:
            r.times_ns.append(struct.unpack_from("<Q", frame, 1)[0])
        elif op == 3:
            _service, call, n = struct.unpack_from("<III", frame, 1)
            r.service_responses.append((call, bytes(frame[13 + n:])))
        elif op == 5:
            status, current, speed, did_seek, n = struct.unpack_from("<BQfBI", frame, 1)
            r.playback_states.append({"status": status, "current_time": current, "speed": speed,
                                      "did_seek": bool(did_seek), "request_id": frame[19:19 + n].decode()})

    async def pump(self, until=lambda r: False, timeout_s: float = 10.0) -> bool:
        """Read frames until ``until(received)`` is true (True) or ``timeout_s`` passes (False)."""
        deadline = time.monotonic() + timeout_s
        while not until(self.received):
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                self._take(await asyncio.wait_for(self.ws.recv(), left))
            except TimeoutError:
                return False
        return True

    def channel(self, topic: str) -> dict | None:
        return next((c for c in self.received.channels.values() if c["topic"] == topic), None)

    async def subscribe(self, channel_id: int) -> int:
        sub = self._next_sub
        self._next_sub += 1
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel_id}]}))
        return sub

    async def set_parameters(self, values: dict, request_id: str) -> None:
        params = [{"name": k, "value": v} for k, v in values.items()]
        await self.ws.send(json.dumps({"op": "setParameters", "parameters": params, "id": request_id}))

    async def call_service(self, service_id: int, call_id: int, payload: bytes, encoding: str = "cdr") -> None:
        enc = encoding.encode()
        await self.ws.send(struct.pack("<BIII", 2, service_id, call_id, len(enc)) + enc + payload)

    async def playback(self, play: bool, speed: float = 1.0, seek_ns: int | None = None,
                       request_id: str = "r") -> None:
        rid = request_id.encode()
        await self.ws.send(struct.pack("<BBfBQI", 3, 0 if play else 1, speed, seek_ns is not None, seek_ns or 0,
                                       len(rid)) + rid)

    def messages_of(self, sub: int) -> list[tuple[int, bytes]]:
        return [(t, d) for s, t, d in self.received.messages if s == sub]
