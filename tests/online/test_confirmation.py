"""The operator's confirmation of a captured target (issue 13 part 3), through `cbgraph
online`'s console interface and the ROS 2 node's adapter, on a scene of real people
(bus.jpg, `cbgraph.sample.scenes`) run by the real network: until the operator confirms,
the loop says `identity: unconfirmed` and the controller holds; after it, it follows."""

from __future__ import annotations

import io
import os
import re
from dataclasses import replace

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from cbgraph.clock import MonotonicClock
from cbgraph.config import load_config
from cbgraph.control import ControlConfig, FollowController
from cbgraph.online.confirm import ConsoleConfirmation
from cbgraph.online.ros_convert import RosbagsMessages, apply_confirmation
from cbgraph.pipeline.frontends import CameraFrontEnd, MeasurementFrontEnd
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.sample.scenes import CAMERA, FPS, make_scene, scene_cast, scene_people
from cbgraph.sources.bag import Frame
from cbgraph.sources.feed import LockstepFeed
from estimators.registry import create

K = CAMERA
ANSWER_AT = 5  # the operator answers while the loop handles this output


@pytest.fixture(scope="module")
def frames():  # type: ignore[no-untyped-def]
    from cbgraph.frontend.config import PoseConfig
    from cbgraph.frontend.pose import PoseNetwork

    os.environ.setdefault("YOLO_OFFLINE", "1")
    sprites = scene_people(PoseNetwork(PoseConfig()).detect, None)
    scene = make_scene("crossing_behind", *scene_cast(sprites, "crossing_behind"))
    depth = np.zeros((480, 640), dtype=np.float32)
    return [
        Frame(round(k * 1e9 / FPS), f.image, depth, K, round(k * 1e9 / FPS))
        for k, f in enumerate(scene.frames[:24])
    ]


def follow(frames, answer, console=None) -> tuple[list[str], list[str], list[float]]:  # type: ignore[no-untyped-def]
    """The loop over `frames` with a controller sink; `answer(front_end, k)` plays the
    operator at output `k`; `console(front_end)`: a further sink, as `cbgraph online` adds
    its console. Returns the identity, the command reason and vx per output."""
    config = load_config(None)
    config = replace(
        config,
        frontend=replace(
            config.frontend, identity=replace(config.frontend.identity, confirm="operator")
        ),
    )
    front_end = CameraFrontEnd(config, K)
    controller = FollowController(ControlConfig(setpoint_m=1.5, min_distance_m=0.5), K)
    identity: list[str] = []
    reasons: list[str] = []
    vx: list[float] = []

    def pilot(out) -> None:  # type: ignore[no-untyped-def]
        k = len(identity)
        identity.append(out.identity)
        command = controller.step(
            out.frame_t_ns, out.estimate, confirmed=not out.awaiting_confirmation
        )
        reasons.append(command.reason)
        vx.append(command.vx_mps)
        answer(front_end, k)

    clock = MonotonicClock()
    sinks = [pilot] if console is None else [console(front_end), pilot]
    loop = FrameLoop(
        LockstepFeed(frames, clock),
        front_end,
        create(config.estimator),
        clock=clock,
        sinks=sinks,
    )
    loop.run()
    return identity, reasons, vx


@pytest.mark.slow
def test_console_confirmation_releases_the_controller(frames) -> None:  # type: ignore[no-untyped-def]
    read_fd, write_fd = os.pipe()
    reader = os.fdopen(read_fd, "r")
    writer = os.fdopen(write_fd, "w")
    printed = io.StringIO()
    console: list[ConsoleConfirmation] = []

    def make_console(front_end):  # type: ignore[no-untyped-def]
        console.append(ConsoleConfirmation(front_end, reader, printed))
        return console[0]

    def operator(front_end, k) -> None:  # type: ignore[no-untyped-def]
        if k == ANSWER_AT:
            writer.write("maybe\n")  # not an answer: said so, ignored
            writer.write("y\n")
            writer.flush()
            assert console[0].answered.wait(10.0)

    identity, reasons, vx = follow(frames, operator, make_console)
    writer.close()
    assert identity[0] == "unconfirmed"  # captured on the first frame
    assert identity[: ANSWER_AT + 1] == ["unconfirmed"] * (ANSWER_AT + 1)
    assert identity[ANSWER_AT + 1 :] == ["confirmed"] * (len(identity) - ANSWER_AT - 1)
    # held while unconfirmed: never an approach
    assert reasons[: ANSWER_AT + 1] == ["awaiting_confirmation"] * (ANSWER_AT + 1)
    assert max(vx[: ANSWER_AT + 1]) <= 0.0
    # then it follows: the person is ~2.5 m away, the set point 1.5 m: it approaches
    assert "tracking" in reasons[ANSWER_AT + 1 :] and max(vx[ANSWER_AT + 1 :]) > 0.0
    assert console[0].answers == [True]
    prompt, said = printed.getvalue().splitlines()
    assert re.fullmatch(
        r"target captured \(track \d+\): is this the person to follow\? \[y/n\]", prompt
    )
    assert said == "answer y or n (got 'maybe')"


def test_console_prompts_once_per_captured_target() -> None:
    from cbgraph.pipeline.records import LoopOutput
    from estimators.records import Estimate, Measurement

    printed = io.StringIO()
    console = ConsoleConfirmation(object(), io.StringIO(""), printed)
    waiting = LoopOutput(
        Estimate.uninitialized(0),
        0,
        0,
        True,
        "not_initialized",
        measurement=Measurement(t_ns=0, track_id=4),
        identity="unconfirmed",
    )
    console(waiting)
    console(waiting)
    assert printed.getvalue() == "target captured (track 4): is this the person to follow? [y/n]\n"
    assert [console.answer(w) for w in ("Y\n", " no ", "", "x")] == [True, False, None, None]
    # no console to read (closed, or captured as under pytest): said once, nothing answered
    closed, said = io.StringIO(), io.StringIO()
    closed.close()
    gone = ConsoleConfirmation(object(), closed, said)
    gone._thread.join(5.0)
    assert said.getvalue() == (
        "no operator console (I/O operation on closed file.); use --confirm auto\n"
    )
    assert gone.answers == []


@pytest.mark.slow
def test_node_adapter_passes_the_bool_message_on(frames) -> None:  # type: ignore[no-untyped-def]
    bool_msg = RosbagsMessages(get_typestore(Stores.ROS2_HUMBLE)).make(
        "std_msgs/msg/Bool", data=True
    )

    def operator(front_end, k) -> None:  # type: ignore[no-untyped-def]
        if k == ANSWER_AT:
            assert apply_confirmation(front_end, bool_msg) is True

    identity, reasons, _ = follow(frames, operator)
    assert identity[ANSWER_AT] == "unconfirmed" and identity[ANSWER_AT + 1] == "confirmed"
    assert reasons[ANSWER_AT] == "awaiting_confirmation"
    # a front end without an identity (the simulation's) ignores the message
    assert apply_confirmation(MeasurementFrontEnd(), bool_msg) is False
