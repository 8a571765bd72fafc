//! Service names and the one place where each service is opened, so that
//! every process (run, client, tests) asks for the same settings. Processes
//! must also share the iceoryx2 config: all use the global default (beware
//! that a `./config/iceoryx2.toml` is picked up silently).

use super::payload::{InputSample, StateSample, StepRequest};
use anyhow::{anyhow, Result};
use iceoryx2::node::NodeState;
use iceoryx2::prelude::*;

/// The service flavour: inter-process, single-threaded ports (`!Send`).
pub type Ipc = ipc::Service;
/// An iceoryx2 node of this process.
pub type IpcNode = Node<Ipc>;
/// Publisher of the state.
pub type StatePublisher = iceoryx2::port::publisher::Publisher<Ipc, StateSample, ()>;
/// Subscriber to the state.
pub type StateSubscriber = iceoryx2::port::subscriber::Subscriber<Ipc, StateSample, ()>;
/// Publisher of client inputs.
pub type InputPublisher = iceoryx2::port::publisher::Publisher<Ipc, InputSample, ()>;
/// Subscriber to client inputs.
pub type InputSubscriber = iceoryx2::port::subscriber::Subscriber<Ipc, InputSample, ()>;
/// Wake-up notifier (model side).
pub type WakeNotifier = iceoryx2::port::notifier::Notifier<Ipc>;
/// Wake-up listener (client side).
pub type WakeListener = iceoryx2::port::listener::Listener<Ipc>;
/// Lock-step server (model side).
pub type StepServer = iceoryx2::port::server::Server<Ipc, StepRequest, (), StateSample, ()>;
/// Lock-step client.
pub type StepClient = iceoryx2::port::client::Client<Ipc, StepRequest, (), StateSample, ()>;

/// Node name of the model process.
pub const MODEL_NODE: &str = "halfcar-run";

/// Default prefix of the service names.
pub const DEFAULT_PREFIX: &str = "halfcar";

/// Subscriber buffer of the state service [samples]; older samples are
/// overwritten (safe overflow) so the loop never waits for a slow client.
pub const STATE_BUFFER: usize = 256;

/// The four service names under one prefix.
#[derive(Clone, Debug)]
pub struct Names {
    pub state: String,
    pub input: String,
    pub wakeup: String,
    pub step: String,
}

impl Names {
    /// `<prefix>/state`, `<prefix>/input`, `<prefix>/wakeup`, `<prefix>/step`.
    pub fn new(prefix: &str) -> Result<Names> {
        let p = prefix.trim_end_matches('/');
        if p.is_empty() || p.chars().any(|c| c.is_whitespace()) {
            return Err(anyhow!(
                "service prefix `{prefix}` must be non-empty and without spaces"
            ));
        }
        Ok(Names {
            state: format!("{p}/state"),
            input: format!("{p}/input"),
            wakeup: format!("{p}/wakeup"),
            step: format!("{p}/step"),
        })
    }
}

fn service_name(name: &str) -> Result<ServiceName> {
    ServiceName::new(name).map_err(|e| anyhow!("invalid service name `{name}`: {e:?}"))
}

/// iceoryx2 logs only errors (its "no config file" notice is expected).
fn quiet_logs() {
    iceoryx2::prelude::set_log_level(LogLevel::Error);
}

/// A node named `name`, with iceoryx2's own signal handling off (the
/// process's handler in `rt::signals` decides when to stop).
pub fn node(name: &str) -> Result<IpcNode> {
    quiet_logs();

    let node_name =
        NodeName::new(name).map_err(|e| anyhow!("invalid node name `{name}`: {e:?}"))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| anyhow!("cannot create iceoryx2 node: {e:?}"))
}

/// Remove what nodes of dead processes (e.g. killed with SIGKILL) left
/// behind: their shared memory, files under the iceoryx2 root and their
/// ports in every service. Returns the number of dead nodes cleaned.
pub fn cleanup_dead_nodes() -> Result<usize> {
    quiet_logs();
    let mut dead = Vec::new();
    Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow!("cannot list iceoryx2 nodes: {e:?}"))?;
    let mut cleaned = 0;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            cleaned += 1;
        }
    }
    Ok(cleaned)
}

/// Number of dead nodes right now (a client uses it to tell that the model
/// died); with `name`, only nodes of that name (`halfcar-run` is the model).
pub fn count_dead_nodes(name: Option<&str>) -> usize {
    use iceoryx2::node::NodeView;
    let mut n = 0;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let matches = match (name, view.details()) {
                (None, _) => true,
                (Some(want), Some(d)) => d.name().as_str() == want,
                (Some(_), None) => false,
            };
            n += matches as usize;
        }
        CallbackProgression::Continue
    });
    n
}

/// The state service.
pub fn state_service(
    node: &IpcNode,
    names: &Names,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, StateSample, ()>> {
    node.service_builder(&service_name(&names.state)?)
        .publish_subscribe::<StateSample>()
        .enable_safe_overflow(true)
        .history_size(1)
        .subscriber_max_buffer_size(STATE_BUFFER)
        .subscriber_max_borrowed_samples(4)
        .max_publishers(4)
        .max_subscribers(16)
        .max_nodes(20)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open service {}: {e:?}", names.state))
}

/// The input service.
pub fn input_service(
    node: &IpcNode,
    names: &Names,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, InputSample, ()>> {
    node.service_builder(&service_name(&names.input)?)
        .publish_subscribe::<InputSample>()
        .enable_safe_overflow(true)
        .history_size(0)
        .subscriber_max_buffer_size(64)
        .subscriber_max_borrowed_samples(4)
        .max_publishers(8)
        .max_subscribers(4)
        .max_nodes(20)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open service {}: {e:?}", names.input))
}

/// The wake-up event service.
pub fn wakeup_service(
    node: &IpcNode,
    names: &Names,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>> {
    node.service_builder(&service_name(&names.wakeup)?)
        .event()
        .max_notifiers(4)
        .max_listeners(16)
        .max_nodes(20)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open service {}: {e:?}", names.wakeup))
}

/// The lock-step request-response service.
pub fn step_service(
    node: &IpcNode,
    names: &Names,
) -> Result<
    iceoryx2::service::port_factory::request_response::PortFactory<
        Ipc,
        StepRequest,
        (),
        StateSample,
        (),
    >,
> {
    node.service_builder(&service_name(&names.step)?)
        .request_response::<StepRequest, StateSample>()
        .max_active_requests_per_client(2)
        .max_response_buffer_size(2)
        .max_servers(2)
        .max_clients(8)
        .max_nodes(20)
        .open_or_create()
        .map_err(|e| anyhow!("cannot open service {}: {e:?}", names.step))
}

/// The model's ports, all on the calling thread.
pub struct ModelPorts {
    pub node: IpcNode,
    pub state: StatePublisher,
    pub input: InputSubscriber,
    pub wakeup: WakeNotifier,
}

impl ModelPorts {
    /// Clean up dead nodes, then open the state, input and wake-up services
    /// and create the model's ports.
    pub fn open(names: &Names) -> Result<(ModelPorts, usize)> {
        let cleaned = cleanup_dead_nodes()?;
        let node = node(MODEL_NODE)?;
        let state = state_service(&node, names)?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the state publisher: {e:?}"))?;
        let input = input_service(&node, names)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the input subscriber: {e:?}"))?;
        let wakeup = wakeup_service(&node, names)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the wake-up notifier: {e:?}"))?;
        Ok((
            ModelPorts {
                node,
                state,
                input,
                wakeup,
            },
            cleaned,
        ))
    }

    /// Publish one sample (loan, write, send); never blocks (safe overflow).
    #[inline]
    pub fn publish(&self, sample: &StateSample) -> bool {
        match self.state.loan_uninit() {
            Ok(slot) => slot.write_payload(*sample).send().is_ok(),
            Err(_) => false,
        }
    }
}
