"""Test nodes for tests/bus (run in-process through the Runner, or as `footfall run tests.bus.echo_node:EchoNode`)."""

from __future__ import annotations

from dataclasses import dataclass

from footfall.bus import Node, on, timer
from footfall.msg import ClockMsg, GroundProfileMsg, JointFrameMsg


class EchoNode(Node):
    """Echoes every valid ClockMsg on echo/in to echo/out (times `factor`), counts profiles, ticks
    on echo/ticks every `tick_period_s`, says on echo/resets when sim time was reset."""

    subscribes = {"echo/in": ClockMsg, "terrain/profile": GroundProfileMsg,
                  "gait/frames": JointFrameMsg}
    publishes = {"echo/out": ClockMsg, "echo/ticks": ClockMsg, "echo/resets": ClockMsg}

    @dataclass(frozen=True, slots=True, kw_only=True)
    class Params:
        factor: int = 1
        tick_period_s: float = 0.0
        tick_fail_at: int = 0          # the tick that raises (0: none), for timer-error reporting

    def setup(self) -> None:
        self.profiles = 0
        self.frames = 0

    def on_in(self, msg: ClockMsg, topic: str) -> None:
        self.publish("echo/out", ClockMsg(stamp_ns=msg.stamp_ns * self.params.factor),
                     agent=msg.header.agent)

    @on("terrain/profile")
    def profile(self, msg: GroundProfileMsg, topic: str) -> None:
        self.profiles += 1
        self.publish("echo/out", ClockMsg(stamp_ns=len(msg.vertices_sz)), agent=msg.header.agent)

    def on_frames(self, msg: JointFrameMsg, topic: str) -> None:
        self.frames += 1
        if msg.step_index == 999:
            raise RuntimeError("step 999 is cursed")   # exercises handler-error reporting

    @timer("tick_period_s")
    def tick(self) -> None:
        if self.timers["tick"].ticks == self.params.tick_fail_at:
            raise RuntimeError(f"tick {self.params.tick_fail_at} is cursed")
        self.publish("echo/ticks", ClockMsg(stamp_ns=self.timers["tick"].ticks))

    def on_time_reset(self, old_ns: int, new_ns: int) -> None:
        # the message carries the old time; its header stamp is the new one (now_ns())
        self.publish("echo/resets", ClockMsg(stamp_ns=old_ns))


NODE = EchoNode
