"""Opens a run's iceoryx2 node and services with the settings of the Rust processes.

iceoryx2 treats an opener's settings as minimum requirements and refuses a service that
offers less, and a service created by the first process to start keeps that process's
settings; so every setting here is the value of `shared-types/src/service/` (`qos`),
whichever process comes first.
"""

import ctypes
import glob
import os

import iceoryx2 as iox2

from .messages import CycleReport, GuidanceCommand, StateSample

# Publish-subscribe services (service.rs `qos`).
MAX_PUBLISHERS = 2
MAX_SUBSCRIBERS = 4
MAX_NODES = 8
HISTORY_SIZE = 0
SUBSCRIBER_MAX_BUFFER_SIZE = 256
SUBSCRIBER_QUEUE_BYTES = 1 << 20
SUBSCRIBER_MAX_BORROWED_SAMPLES = 4
# Event services.
MAX_NOTIFIERS = 2
MAX_LISTENERS = 4
EVENT_ID_MAX_VALUE = 7
EVENT_DATA = 1
EVENT_NOTIFIER_DROPPED = 2
EVENT_NOTIFIER_DEAD = 3

# Service names.
STATE = "state"
COMMAND = "command"
TICK_REPORT = "tick_report"
CYCLE_REPORT = "cycle_report"
STATE_EVENT = "state_event"
COMMAND_EVENT = "command_event"

#: The node name the plant and the monitor watch for.
GUIDANCE_NODE = "guidance"
#: The plant's node name (the guidance watches it).
PLANT_NODE = "plant"


class IpcError(Exception):
    """A node or service of the run could not be opened."""


def buffer_size_for(size: int) -> int:
    """Subscriber queue depth for a payload of `size` bytes (service.rs `qos::buffer_size_for`)."""
    return max(SUBSCRIBER_QUEUE_BYTES // max(size, 1), SUBSCRIBER_MAX_BUFFER_SIZE)


def run_config(run):
    """iceoryx2's default config with the run's root and prefix (service.rs `run_config`)."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    config = iox2.config.default()
    config.global_cfg.root_path = iox2.Path.new(run.root)
    config.global_cfg.prefix = iox2.FileName.new(run.prefix)
    return config


def make_node(run, config, name=GUIDANCE_NODE):
    """The process's node. iceoryx2's signal handling is off: the SDK handles SIGINT and
    SIGTERM itself (`Guidance.run`)."""
    try:
        node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(name))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
    except Exception as e:
        raise IpcError(f"creating the iceoryx2 node {name!r} of run {run.run_id}: {e!r}") from e
    _owner_only_counter(run)
    return node


def _owner_only_counter(run):
    """iceoryx2 makes the run's node-id counter world read-write; the Rust processes make it
    owner-only (service.rs, "Permissions"), and so does this one."""
    for path in glob.glob(f"/dev/shm/{run.prefix}*.global_mgmt"):
        try:
            if os.stat(path).st_uid == os.geteuid():
                os.chmod(path, 0o600)
        except OSError:
            pass


def open_pubsub(node, service, payload):
    """The publish-subscribe service `service` of `payload` with the project's settings."""
    try:
        return (
            node.service_builder(iox2.ServiceName.new(service))
            .publish_subscribe(payload)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .history_size(HISTORY_SIZE)
            .subscriber_max_buffer_size(buffer_size_for(ctypes.sizeof(payload)))
            .subscriber_max_borrowed_samples(SUBSCRIBER_MAX_BORROWED_SAMPLES)
            .enable_safe_overflow(True)
            .open_or_create()
        )
    except Exception as e:
        raise IpcError(f"opening service {service!r} ({payload.type_name()}): {e!r}") from e


def open_event(node, service):
    """The event service `service` with the project's settings."""
    try:
        return (
            node.service_builder(iox2.ServiceName.new(service))
            .event()
            .max_notifiers(MAX_NOTIFIERS)
            .max_listeners(MAX_LISTENERS)
            .max_nodes(MAX_NODES)
            .event_id_max_value(EVENT_ID_MAX_VALUE)
            .disable_deadline()
            .disable_notifier_created_event()
            .notifier_dropped_event(iox2.EventId.new(EVENT_NOTIFIER_DROPPED))
            .notifier_dead_event(iox2.EventId.new(EVENT_NOTIFIER_DEAD))
            .open_or_create()
        )
    except Exception as e:
        raise IpcError(f"opening event service {service!r}: {e!r}") from e


class GuidancePorts:
    """A guidance's ports: states and their event in, commands, their event and cycle
    reports out."""

    def __init__(self, node):
        self.states = open_pubsub(node, STATE, StateSample).subscriber_builder().create()
        self.commands = open_pubsub(node, COMMAND, GuidanceCommand).publisher_builder().create()
        self.reports = open_pubsub(node, CYCLE_REPORT, CycleReport).publisher_builder().create()
        self.command_event = (
            open_event(node, COMMAND_EVENT)
            .notifier_builder()
            .default_event_id(iox2.EventId.new(EVENT_DATA))
            .create()
        )
        self.state_event = open_event(node, STATE_EVENT).listener_builder().create()

    def receive_states(self):
        """Every queued state, oldest first, copied out of shared memory."""
        out = []
        while True:
            sample = self.states.receive()
            if sample is None:
                return out
            st = StateSample()
            ctypes.memmove(ctypes.byref(st), sample.payload_ptr, ctypes.sizeof(st))
            del sample
            out.append(st)

    def wait_states(self, timeout_s: float):
        """Waits up to `timeout_s` for the plant's state event (returns at once if one is
        pending)."""
        self.state_event.timed_wait(iox2.Duration.from_micros(max(1, int(timeout_s * 1e6))))

    def send_command(self, cmd):
        """Publishes `cmd`, then wakes the plant."""
        self.commands.send_copy(cmd)
        self.command_event.notify()

    def send_report(self, rep):
        """Publishes a cycle report."""
        self.reports.send_copy(rep)


def plant_liveness(config):
    """`"alive"`, `"dead"` or `"absent"`: the plant's node in the run's node list (`None`
    when the list cannot be read)."""
    try:
        states = iox2.Node.list(iox2.ServiceType.Ipc, config)
    except Exception:
        return None
    found = "absent"
    for s in states:
        kind, view = _node_state(s)
        if view is None:
            continue
        try:
            details = view.details
            name = details.name.as_str() if details is not None else None
        except Exception:
            name = None
        if name == PLANT_NODE:
            if kind == "alive":
                return "alive"
            found = "dead"
    return found


def _node_state(s):
    """(`"alive"` | `"dead"` | other, the node's view) of one entry of `Node.list`."""
    for kind, cls in (("alive", iox2.NodeState.Alive), ("dead", iox2.NodeState.Dead)):
        if isinstance(s, cls):
            return kind, getattr(s, "_0", None)
    return "other", None
