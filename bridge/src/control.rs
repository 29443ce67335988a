//! A request-response service beside a loop, for commands to a running process (the live fault
//! service `<prefix>/faults`): the process serves requests between its cycles, a command-line
//! client asks and waits for the answer.

use crate::transport::{iceoryx2_config, open_node, setup_error, Payload, TransportError};
use core::time::Duration;
use iceoryx2::port::client::Client;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use std::time::Instant;

fn service<S: Service, Req: Payload, Resp: Payload>(
    node: &Node<S>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::request_response::PortFactory<S, Req, (), Resp, ()>, TransportError> {
    let service_name: ServiceName = name.try_into().map_err(|e| setup_error("use service name", name, e))?;
    node.service_builder(&service_name)
        .request_response::<Req, Resp>()
        .open_or_create()
        .map_err(|e| setup_error("open or create request-response service", name, e))
}

/// The serving side: one server on the service `name`.
pub struct ControlServer<S: Service, Req: Payload, Resp: Payload> {
    server: Server<S, Req, (), Resp, ()>,
    /// Keeps the node, which owns the port's liveness record.
    _node: Node<S>,
}

impl<S: Service, Req: Payload, Resp: Payload> ControlServer<S, Req, Resp> {
    /// Opens (or creates) the service `name` in `domain` and its server.
    pub fn open(domain: &str, name: &str) -> Result<Self, TransportError> {
        let node = open_node::<S>(&iceoryx2_config(domain)?, "attitude-rt-control")?;
        let server = service::<S, Req, Resp>(&node, name)?.server_builder().create().map_err(|e| setup_error("create server on", name, e))?;
        Ok(ControlServer { server, _node: node })
    }

    /// Answers every pending request with `answer`; returns how many it answered. Without a
    /// request it touches only the server's queue.
    pub fn serve(&self, mut answer: impl FnMut(&Req) -> Resp) -> Result<usize, TransportError> {
        let mut served = 0;
        while let Some(request) = self.server.receive().map_err(|e| setup_error("receive a request on", "the control service", e))? {
            let response = answer(request.payload());
            request.send_copy(response).map_err(TransportError::Send)?;
            served += 1;
        }
        Ok(served)
    }
}

/// Sends `request` to the server of the service `name` in `domain` and waits up to `timeout`
/// for its answer; `Ok(None)` when none came (no process serves the service).
pub fn request<S: Service, Req: Payload, Resp: Payload>(
    domain: &str,
    name: &str,
    request: Req,
    timeout: Duration,
) -> Result<Option<Resp>, TransportError> {
    let node = open_node::<S>(&iceoryx2_config(domain)?, "attitude-rt-control-client")?;
    let client: Client<S, Req, (), Resp, ()> =
        service::<S, Req, Resp>(&node, name)?.client_builder().create().map_err(|e| setup_error("create client on", name, e))?;
    // Sent once: a request taken twice would act twice.
    let pending = client.send_copy(request).map_err(|e| setup_error("send a request on", name, e))?;
    let started = Instant::now();
    while started.elapsed() < timeout {
        if let Some(response) = pending.receive().map_err(|e| setup_error("receive a response on", name, e))? {
            return Ok(Some(*response.payload()));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(None)
}
