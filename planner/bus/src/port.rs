//! Ports on the stack's topics: a [`Sender`] publishes and notifies in one call, a [`Receiver`]
//! reads samples and holds the listener a process waits on. Every side opens the services
//! through [`Bus`] with the same settings ([`crate::topic`]).

use std::fmt::Debug;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use planner::ids::{ProcessName, RunId};

use crate::topic::{HISTORY, MAX_NOTIFIERS, MAX_PUBLISHERS, MAX_SUBSCRIBERS, Topic};

type Source = Box<dyn std::error::Error + Send + Sync>;

/// The node of one process of a run could not be created.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error("the iceoryx2 prefix of run `{run_id}` is not a valid file name")]
    Prefix {
        run_id: RunId,
        #[source]
        source: Source,
    },
    #[error("cannot create the iceoryx2 node `{name}`")]
    Node {
        name: ProcessName,
        #[source]
        source: Source,
    },
}

/// A port on a topic could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    #[error("cannot open the iceoryx2 service `{service}`")]
    Service {
        service: String,
        #[source]
        source: Source,
    },
    #[error("cannot create a {port} port on `{service}`")]
    Port {
        port: &'static str,
        service: &'static str,
        #[source]
        source: Source,
    },
}

/// A sample could not be sent.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    #[error("cannot send on `{service}`")]
    Send {
        service: &'static str,
        #[source]
        source: iceoryx2::port::SendError,
    },
    #[error("cannot loan a sample on `{service}`")]
    Loan {
        service: &'static str,
        #[source]
        source: iceoryx2::port::LoanError,
    },
    #[error("cannot notify the readers of `{service}`")]
    Notify {
        service: &'static str,
        #[source]
        source: iceoryx2::port::notifier::NotifierNotifyError,
    },
}

/// A sample could not be received.
#[derive(Debug, thiserror::Error)]
#[error("cannot receive on `{service}`")]
pub struct ReceiveError {
    service: &'static str,
    #[source]
    source: iceoryx2::port::ReceiveError,
}

/// One process's connection to the bus of a run.
#[derive(Debug)]
pub struct Bus {
    node: Node<ipc::Service>,
}

impl Bus {
    /// The node of process `name` in run `run_id` (its own iceoryx2 prefix). Ctrl-C and
    /// SIGTERM make the node's waits return, so each process leaves its loop, flushes and drops
    /// in order.
    pub fn open(run_id: &RunId, name: ProcessName) -> Result<Bus, ConnectError> {
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(run_id.prefix().as_bytes()).map_err(|e| ConnectError::Prefix {
                run_id: run_id.clone(),
                source: Box::new(e),
            })?;
        let node_error = |e: Source| ConnectError::Node { name, source: e };
        let node_name = NodeName::new(name.as_str()).map_err(|e| node_error(Box::new(e)))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| node_error(Box::new(e)))?;
        Ok(Bus { node })
    }

    /// The iceoryx2 node (for wait sets and `node.wait`).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    fn service_name(name: &str) -> Result<ServiceName, PortError> {
        name.try_into()
            .map_err(
                |e: iceoryx2::service::service_name::ServiceNameError| PortError::Service {
                    service: name.to_string(),
                    source: Box::new(e),
                },
            )
    }

    fn event<T>(
        &self,
        topic: Topic<T>,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, PortError> {
        let name = Self::service_name(topic.name())?;
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_NOTIFIERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| PortError::Service {
                service: format!("{} (event)", topic.name()),
                source: Box::new(e),
            })
    }

    fn notifier<T>(&self, topic: Topic<T>) -> Result<Notifier<ipc::Service>, PortError> {
        self.event(topic)?
            .notifier_builder()
            .create()
            .map_err(|e| port_error("notifier", topic, e))
    }

    fn listener<T>(&self, topic: Topic<T>) -> Result<Listener<ipc::Service>, PortError> {
        self.event(topic)?
            .listener_builder()
            .create()
            .map_err(|e| port_error("listener", topic, e))
    }

    fn pubsub<T: Debug + ZeroCopySend>(
        &self,
        topic: Topic<T>,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        PortError,
    > {
        let name = Self::service_name(topic.name())?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(HISTORY)
            .subscriber_max_buffer_size(topic.buffer())
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| PortError::Service {
                service: topic.name().to_string(),
                source: Box::new(e),
            })
    }

    /// A sender on `topic`: a publisher and the notifier of its event service.
    pub fn sender<T: Debug + ZeroCopySend>(&self, topic: Topic<T>) -> Result<Sender<T>, PortError> {
        let publisher = self
            .pubsub(topic)?
            .publisher_builder()
            .create()
            .map_err(|e| port_error("publisher", topic, e))?;
        Ok(Sender {
            topic,
            publisher,
            notifier: self.notifier(topic)?,
        })
    }

    /// A receiver on `topic`: a subscriber and the listener of its event service.
    pub fn receiver<T: Debug + ZeroCopySend>(
        &self,
        topic: Topic<T>,
    ) -> Result<Receiver<T>, PortError> {
        let subscriber = self
            .pubsub(topic)?
            .subscriber_builder()
            .create()
            .map_err(|e| port_error("subscriber", topic, e))?;
        Ok(Receiver {
            topic,
            subscriber,
            listener: self.listener(topic)?,
        })
    }
}

fn port_error<T>(
    port: &'static str,
    topic: Topic<T>,
    e: impl std::error::Error + Send + Sync + 'static,
) -> PortError {
    PortError::Port {
        port,
        service: topic.name(),
        source: Box::new(e),
    }
}

/// Publishes on a topic and wakes its readers, in one call.
#[derive(Debug)]
pub struct Sender<T: Debug + ZeroCopySend + 'static> {
    topic: Topic<T>,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + 'static> Sender<T> {
    /// Sends a copy of `value` and notifies.
    pub fn send(&self, value: T) -> Result<(), SendError> {
        self.publisher
            .send_copy(value)
            .map_err(|source| SendError::Send {
                service: self.topic.name(),
                source,
            })?;
        self.notify()
    }

    /// Writes a sample in place in shared memory and sends it, without notifying (a sample
    /// that goes out just before another one that wakes the same readers): the loaned memory
    /// is zeroed, `write` fills it, nothing is built elsewhere and copied in.
    pub fn send_in_place_quietly(&self, write: impl FnOnce(&mut T)) -> Result<(), SendError>
    where
        T: bytemuck::Zeroable,
    {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|source| SendError::Loan {
                service: self.topic.name(),
                source,
            })?;
        let slot = sample.payload_mut().as_mut_ptr();
        #[allow(unsafe_code)]
        // SAFETY: `slot` points at the loaned payload, valid for one `T` and not aliased
        // while the sample is borrowed here; all-zero bytes are a valid `T` (`Zeroable`, which
        // the derive checks field by field), so after `write_bytes` the payload is
        // initialized and `assume_init` is sound.
        let mut sample = unsafe {
            std::ptr::write_bytes(slot, 0, 1);
            sample.assume_init()
        };
        write(sample.payload_mut());
        sample.send().map(|_| ()).map_err(|source| SendError::Send {
            service: self.topic.name(),
            source,
        })
    }

    /// Like [`Sender::send_in_place_quietly`], and wakes the readers.
    pub fn send_in_place(&self, write: impl FnOnce(&mut T)) -> Result<(), SendError>
    where
        T: bytemuck::Zeroable,
    {
        self.send_in_place_quietly(write)?;
        self.notify()
    }

    /// Wakes the topic's readers.
    pub fn notify(&self) -> Result<(), SendError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| SendError::Notify {
                service: self.topic.name(),
                source,
            })
    }

    /// Connects subscribers that came since the last send (a late or restarted reader gets
    /// the history at once, not at the next send).
    pub fn update_connections(&self) {
        if let Err(e) = self.publisher.update_connections() {
            tracing::debug!("`{}`: updating connections failed: {e}", self.topic.name());
        }
    }
}

/// Reads a topic; its listener is what a process's wait set waits on.
#[derive(Debug)]
pub struct Receiver<T: Debug + ZeroCopySend + 'static> {
    topic: Topic<T>,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + 'static> Receiver<T> {
    /// The next unread sample, in shared memory, if any.
    pub fn receive(&self) -> Result<Option<Sample<ipc::Service, T, ()>>, ReceiveError> {
        self.subscriber.receive().map_err(|source| ReceiveError {
            service: self.topic.name(),
            source,
        })
    }

    /// The newest unread sample, dropping older ones.
    pub fn latest(&self) -> Result<Option<Sample<ipc::Service, T, ()>>, ReceiveError> {
        let mut last = None;
        while let Some(s) = self.receive()? {
            last = Some(s);
        }
        Ok(last)
    }

    /// The listener of the topic's event service (attach it to a wait set).
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Consumes the pending notifications (after a wake-up), without blocking.
    pub fn clear_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }

    /// The low-latency mode's wait: spins on the subscriber for at most `budget` and returns
    /// the first sample that arrives. Spinning keeps the CPU awake, so a sample is seen within
    /// a microsecond of its publication instead of after a wake-up through the kernel (and,
    /// on a virtual machine, through the hypervisor); it costs that CPU time.
    pub fn spin_receive(
        &self,
        budget: std::time::Duration,
    ) -> Result<Option<Sample<ipc::Service, T, ()>>, ReceiveError> {
        let started = std::time::Instant::now();
        loop {
            if let Some(s) = self.receive()? {
                return Ok(Some(s));
            }
            if started.elapsed() >= budget {
                return Ok(None);
            }
            for _ in 0..16 {
                std::hint::spin_loop();
            }
        }
    }
}
