//! Commands and operations: the queue (one command in flight at a time),
//! the replies matched to it by address, write verification, retries and
//! timeouts.
//!
//! Data packets never wait behind a command: a reply is matched while shots
//! keep arriving (see [`super::input`]).

use std::time::Instant;

use super::{
    Event, InFlight, Link, LinkError, Request, RequestId, StreamError, Transmit, TransmitKind,
};
use crate::command::{Command, ExpectedReply};
use crate::ops::{OpStep, Operation, OperationError, OperationOutput, OperationState};

impl Link {
    /// Queues a command. Commands are sent one at a time; one-byte commands
    /// complete when sent, memory commands when their reply arrives.
    pub fn send_command(&mut self, now: Instant, command: Command) -> Result<RequestId, LinkError> {
        if !command.supported_by(self.model, self.firmware) {
            return Err(LinkError::Unsupported {
                model: self.model,
                firmware: self.firmware,
                command,
            });
        }
        Ok(self.enqueue(now, command, None, None))
    }

    /// Starts a higher-level operation (a sequence of memory commands).
    pub fn start_operation(&mut self, now: Instant, op: Operation) -> Result<RequestId, LinkError> {
        let asked = Some(op.clone());
        let (state, command) = OperationState::start(op, self.model, self.firmware, self.mtu)
            .map_err(|command| LinkError::Unsupported {
                model: self.model,
                firmware: self.firmware,
                command,
            })?;
        Ok(self.enqueue(now, command, Some(state), asked))
    }

    /// Gives the request the next id and queues it; sends it at once when
    /// nothing is in flight.
    fn enqueue(
        &mut self,
        now: Instant,
        command: Command,
        op: Option<OperationState>,
        asked: Option<Operation>,
    ) -> RequestId {
        self.next_request += 1;
        let id = RequestId(self.next_request);
        self.queue.push_back(Request {
            id,
            command,
            op,
            asked,
        });
        if self.in_flight.is_none() {
            self.start_next(now);
        }
        id
    }

    fn start_next(&mut self, now: Instant) {
        while self.in_flight.is_none() {
            let Some(mut request) = self.queue.pop_front() else {
                return;
            };
            if let Some(op) = request.asked.take()
                && let Ok((state, command)) =
                    OperationState::start(op, self.model, self.firmware, self.mtu)
            {
                request.command = command;
                request.op = Some(state);
            }
            self.launch(now, request);
        }
    }

    fn launch(&mut self, now: Instant, request: Request) {
        self.transmit_command(&request.command);
        if request.command.expected_reply() == ExpectedReply::None {
            self.events.push_back(Event::CommandDone {
                id: request.id,
                command: request.command,
                reply: None,
            });
            return;
        }
        self.in_flight = Some((
            InFlight {
                id: request.id,
                command: request.command,
                sent_at: now,
                attempts: 1,
            },
            request.op,
        ));
    }

    pub(super) fn transmit_command(&mut self, command: &Command) {
        // Every command was checked against the model when queued; one that
        // has no bytes on this model is never sent.
        let Some(bytes) = command.encode_for(self.model) else {
            return;
        };
        self.transmits.push_back(Transmit {
            bytes,
            kind: TransmitKind::Command,
        });
    }

    /// Lets time pass: drops stale partial packets, retries or fails
    /// commands whose reply is overdue.
    pub fn handle_timeout(&mut self, now: Instant) {
        self.expire_partial(now);
        let overdue = self
            .in_flight
            .as_ref()
            .is_some_and(|(f, _)| now >= f.sent_at + self.config.timeout_for(&f.command));
        if !overdue {
            return;
        }
        let Some((mut flight, op)) = self.in_flight.take() else {
            return;
        };
        if flight.attempts < self.config.attempts {
            flight.attempts += 1;
            flight.sent_at = now;
            self.stats.retries += 1;
            self.transmit_command(&flight.command);
            self.in_flight = Some((flight, op));
        } else {
            self.events.push_back(Event::RequestFailed {
                id: flight.id,
                error: OperationError::Timeout {
                    command: flight.command,
                    attempts: flight.attempts,
                },
            });
            self.start_next(now);
        }
    }

    pub(super) fn reply(&mut self, now: Instant, address: u16, data: Vec<u8>, raw: &[u8]) {
        let matches = self
            .in_flight
            .as_ref()
            .and_then(|(f, _)| match f.command.expected_reply() {
                ExpectedReply::Memory { address: a, verify } if a == address && data.len() == 4 => {
                    Some(verify.map(|v| v.to_vec()))
                }
                ExpectedReply::Block {
                    address: a,
                    len,
                    verify,
                } if a == address && data.len() == len as usize => Some(verify),
                _ => None,
            });
        let Some(verify) = matches else {
            self.discard(raw.to_vec(), StreamError::UnexpectedReply { address });
            return;
        };
        let Some((flight, op)) = self.in_flight.take() else {
            return;
        };
        if let Some(expected) = verify
            && expected != data
        {
            self.events.push_back(Event::RequestFailed {
                id: flight.id,
                error: OperationError::WriteMismatch {
                    address,
                    written: expected,
                    read_back: data,
                },
            });
            self.start_next(now);
            return;
        }
        match op {
            None => self.events.push_back(Event::CommandDone {
                id: flight.id,
                command: flight.command,
                reply: Some(data),
            }),
            Some(mut state) => match state.on_reply(address, &data) {
                OpStep::Next(command) => {
                    self.launch(
                        now,
                        Request {
                            id: flight.id,
                            command,
                            op: Some(state),
                            asked: None,
                        },
                    );
                    return;
                }
                OpStep::Done(output) => {
                    if let OperationOutput::Firmware(f) = output {
                        self.firmware = Some(f);
                    }
                    self.events.push_back(Event::OperationDone {
                        id: flight.id,
                        output,
                    });
                }
                OpStep::Failed(error) => self.events.push_back(Event::RequestFailed {
                    id: flight.id,
                    error,
                }),
            },
        }
        self.start_next(now);
    }
}
