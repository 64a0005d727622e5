//! Opening services and creating ports with the project's QoS.

use super::*;

/// The publish-subscribe port factory of payload `T`.
pub type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// A publisher of payload `T`.
pub type Publisher<T> = iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>;
/// A subscriber of payload `T`.
pub type Subscriber<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;
/// The event port factory.
pub type Event = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;
/// An event notifier.
pub type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;
/// An event listener.
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;
/// A process's iceoryx2 node (from [`make_node`]).
pub type IpcNode = Node<ipc::Service>;
/// The iceoryx2 config of a run (see [`run_config`]).
pub type RunConfig = iceoryx2::config::Config;

/// The `map_err` closure into the [`PortError`] variant `$variant` (one with `run`,
/// `service` and `source`), naming `$node`'s run and the service `$service`.
macro_rules! service_err {
    ($variant:ident, $node:expr, $service:expr) => {
        |source| PortError::$variant {
            run: run_of($node),
            service: $service.to_owned(),
            source,
        }
    };
}

fn run_of(node: &Node<ipc::Service>) -> String {
    let prefix = node.config().global.prefix.as_str();
    prefix
        .strip_prefix(PREFIX_BASE)
        .and_then(|s| s.strip_suffix('_'))
        .unwrap_or(prefix)
        .to_owned()
}

pub(super) fn service_name(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<ServiceName, PortError> {
    ServiceName::new(service).map_err(service_err!(InvalidServiceName, node, service))
}

/// Opens (or creates) the publish-subscribe service `service` of payload `T` with the
/// project's [`qos`].
pub fn open_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<PubSub<T>, PortError> {
    node.service_builder(&service_name(node, service)?)
        .publish_subscribe::<T>()
        .max_publishers(qos::MAX_PUBLISHERS)
        .max_subscribers(qos::MAX_SUBSCRIBERS)
        .max_nodes(qos::MAX_NODES)
        .history_size(qos::HISTORY_SIZE)
        .subscriber_max_buffer_size(qos::buffer_size_for(std::mem::size_of::<T>()))
        .subscriber_max_borrowed_samples(qos::SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .enable_safe_overflow(qos::ENABLE_SAFE_OVERFLOW)
        .open_or_create()
        .map_err(service_err!(OpenPubSub, node, service))
}

/// Defines `$name(node, service)`: opens the publish-subscribe service `service` of `T`
/// ([`open_pubsub`]) and creates a `$port` on it with `$builder`.
macro_rules! pubsub_port {
    ($(#[$m:meta])* $name:ident: $port:ident by $builder:ident or $variant:ident) => {
        $(#[$m])*
        pub fn $name<T: Debug + ZeroCopySend + 'static>(
            node: &Node<ipc::Service>,
            service: &str,
        ) -> Result<$port<T>, PortError> {
            open_pubsub::<T>(node, service)?
                .$builder()
                .create()
                .map_err(service_err!($variant, node, service))
        }
    };
}

pubsub_port!(
    /// Opens the service `service` and creates a publisher on it. The publisher keeps the
    /// service open; the port factory is not needed afterwards.
    open_publisher: Publisher by publisher_builder or CreatePublisher
);

pubsub_port!(
    /// Opens the service `service` and creates a subscriber with the full
    /// [`qos::SUBSCRIBER_MAX_BUFFER_SIZE`] queue on it.
    open_subscriber: Subscriber by subscriber_builder or CreateSubscriber
);

/// [`open_publisher`] on the service of `T` ([`Topic::SERVICE`]).
pub fn publisher_for<T: Topic>(node: &Node<ipc::Service>) -> Result<Publisher<T>, PortError> {
    open_publisher::<T>(node, T::SERVICE)
}

/// [`open_subscriber`] on the service of `T` ([`Topic::SERVICE`]).
pub fn subscriber_for<T: Topic>(node: &Node<ipc::Service>) -> Result<Subscriber<T>, PortError> {
    open_subscriber::<T>(node, T::SERVICE)
}

/// Opens (or creates) the event service `service` with the project's [`qos`]: no deadline,
/// ids up to [`qos::EVENT_ID_MAX_VALUE`], [`event_id::NOTIFIER_DROPPED`] and
/// [`event_id::NOTIFIER_DEAD`] emitted automatically.
pub fn open_event(node: &Node<ipc::Service>, service: &str) -> Result<Event, PortError> {
    node.service_builder(&service_name(node, service)?)
        .event()
        .max_notifiers(qos::MAX_NOTIFIERS)
        .max_listeners(qos::MAX_LISTENERS)
        .max_nodes(qos::MAX_NODES)
        .event_id_max_value(qos::EVENT_ID_MAX_VALUE)
        .disable_deadline()
        .disable_notifier_created_event()
        .notifier_dropped_event(event_id::NOTIFIER_DROPPED)
        .notifier_dead_event(event_id::NOTIFIER_DEAD)
        .open_or_create()
        .map_err(service_err!(OpenEvent, node, service))
}

/// Opens the event service `service` and creates a notifier whose `notify()` sends
/// [`event_id::DATA`].
pub fn open_notifier(node: &Node<ipc::Service>, service: &str) -> Result<Notifier, PortError> {
    let event = open_event(node, service)?;
    event
        .notifier_builder()
        .default_event_id(event_id::DATA)
        .create()
        .map_err(service_err!(CreateNotifier, node, service))
}

/// Opens the event service `service` and creates a listener on it.
pub fn open_listener(node: &Node<ipc::Service>, service: &str) -> Result<Listener, PortError> {
    open_event(node, service)?
        .listener_builder()
        .create()
        .map_err(service_err!(CreateListener, node, service))
}
