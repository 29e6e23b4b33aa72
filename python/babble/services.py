"""Service names and QoS, as ``babble-protocol`` defines them
(``protocol/src/services.rs``; ``babblectl protocol`` prints them and
``tests/test_layout.py`` checks these against it).

iceoryx2 treats QoS given to ``open_or_create`` as the creator's settings
or, when the service exists, as minimum requirements: a Python process that
creates a service first must create it exactly as babbled would.
"""

import os

import iceoryx2 as iox2

from . import messages as m
from .errors import NoDaemon

COMMAND = "command"
STATE = "state"
DEMO = "demo"
DEMO_OBSERVED = "demo_observed"
IK = "ik"
FK = "fk"
CONTROL = "control"
STATUS = "status"
QUERY = "query"
ANSWER = "answer"

STATE_BUFFER = 16
COMMAND_BUFFER = 16
STATUS_BUFFER = 4
MAX_CLIENTS = 32
MAX_ACTIVE_REQUESTS = 8
MAX_SUBSCRIBERS = 16
MAX_NODES = 64
MAX_PUBLISHERS = 2
MAX_SERVERS = 1
RESPONSE_BUFFER = 2
MAX_NOTIFIERS = MAX_CLIENTS + 4

#: Publish-subscribe services: payload and subscriber buffer.
PUBSUB = {
    COMMAND: (m.JointCommand, COMMAND_BUFFER),
    STATE: (m.RobotState, STATE_BUFFER),
    STATUS: (m.Status, STATUS_BUFFER),
    DEMO_OBSERVED: (m.Position, STATE_BUFFER),
}
#: Request-response services: request and response payloads.
REQRESP = {
    IK: (m.IkRequest, m.KinematicsAnswer),
    FK: (m.FkRequest, m.KinematicsAnswer),
    DEMO: (m.Position, m.DemoVerdict),
    CONTROL: (m.ControlRequest, m.ControlAnswer),
}
#: Event services: every data service's companion, and the query/answer pair.
EVENTS = [f"{s}/event" for s in (*PUBSUB, *REQRESP, QUERY, ANSWER)]


def pubsub_qos(buffer):
    return {
        "max_publishers": MAX_PUBLISHERS,
        "max_subscribers": MAX_SUBSCRIBERS,
        "subscriber_max_buffer_size": buffer,
        "history_size": 0,
        "enable_safe_overflow": True,
        "max_nodes": MAX_NODES,
    }


REQRESP_QOS = {
    "max_servers": MAX_SERVERS,
    "max_clients": MAX_CLIENTS,
    "max_active_requests_per_client": MAX_ACTIVE_REQUESTS,
    "max_response_buffer_size": RESPONSE_BUFFER,
    "enable_safe_overflow_for_requests": True,
    "enable_safe_overflow_for_responses": True,
    "max_nodes": MAX_NODES,
}

EVENT_QOS = {
    "max_notifiers": MAX_NOTIFIERS,
    "max_listeners": MAX_SUBSCRIBERS,
    "max_nodes": MAX_NODES,
}


def describe():
    """The service list in the form ``babblectl protocol`` prints it."""
    out = []
    for name, (payload, buffer) in PUBSUB.items():
        out.append(
            {
                "name": name,
                "pattern": "publish_subscribe",
                "payload": payload.__name__,
                "qos": pubsub_qos(buffer),
            }
        )
    for name, (req, resp) in REQRESP.items():
        out.append(
            {
                "name": name,
                "pattern": "request_response",
                "request": req.__name__,
                "response": resp.__name__,
                "qos": REQRESP_QOS,
            }
        )
    for name in EVENTS:
        out.append({"name": name, "pattern": "event", "qos": EVENT_QOS})
    return out


def _apply(builder, qos):
    for key, value in qos.items():
        builder = getattr(builder, key)(value)
    return builder


def _name(prefix, service):
    s = f"{prefix}/{service}"
    try:
        return iox2.ServiceName.new(s)
    except Exception as e:  # iceoryx2 raises its own SemanticStringError
        raise NoDaemon(f"invalid service name '{s}': {e}") from None


def _opened(prefix, service, build):
    try:
        return build()
    except Exception as e:
        raise NoDaemon(
            f"cannot open babble service '{service}' under prefix '{prefix}': "
            f"{type(e).__name__} {e} (another babble version, or processes of "
            "different Unix users? iceoryx2 connects only processes of the same user)"
        ) from None


_LOGGING = []


def node(name):
    """An iceoryx2 node of this process. Signals stay Python's (Ctrl-C
    raises KeyboardInterrupt as usual)."""
    full = f"{name}-{os.getpid()}"
    if not _LOGGING:
        # iceoryx2's own messages (e.g. "no config file was loaded") only
        # from errors on, unless IOX2_LOG_LEVEL asks for more.
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        _LOGGING.append(True)
    try:
        return (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(full))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
    except Exception as e:
        raise NoDaemon(
            f"cannot create IPC node '{full}': {type(e).__name__} {e} "
            "(iceoryx2 connects only processes of the same Unix user)"
        ) from None


def pubsub(node, prefix, service):
    payload, buffer = PUBSUB[service]
    n = _name(prefix, service)
    return _opened(
        prefix,
        service,
        lambda: _apply(
            node.service_builder(n).publish_subscribe(payload), pubsub_qos(buffer)
        ).open_or_create(),
    )


def reqresp(node, prefix, service):
    req, resp = REQRESP[service]
    n = _name(prefix, service)
    return _opened(
        prefix,
        service,
        lambda: _apply(
            node.service_builder(n).request_response(req, resp), REQRESP_QOS
        ).open_or_create(),
    )


def event(node, prefix, service):
    n = _name(prefix, f"{service}/event")
    return _opened(
        prefix,
        f"{service}/event",
        lambda: _apply(node.service_builder(n).event(), EVENT_QOS).open_or_create(),
    )
