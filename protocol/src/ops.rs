//! Higher-level operations built from memory commands: firmware and
//! hardware version, serial number, status word, calibration coefficients.
//!
//! An operation is a small state machine that names the next command and
//! digests each reply; the [`crate::link::Link`] sends the commands, retries
//! them and matches their replies. On DistoX-BLE every read and write is a
//! block command (`3D`/`3E`, never the classic `38`/`39`, which the
//! DistoX-BLE sheet does not define as memory access): the coefficient block
//! moves in one command, as its author recommends, when the link's MTU lets
//! the frame through in one write, otherwise in the largest pieces that fit.
//! Elsewhere four bytes at a time. SAP5, SAP6 and BRIC have no memory
//! commands, so every operation is refused for them.

use crate::coefficients::{self, CoefficientBlock};
use crate::command::Command;
use crate::firmware::{Firmware, Hardware, StatusWord, address};
use crate::model::DeviceModel;

/// What the application can ask the device.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Operation {
    /// Read the firmware version (0xE000).
    FirmwareVersion,
    /// Read the hardware version (0xE004; X310 family).
    HardwareVersion,
    /// Read the serial number (0x8008).
    SerialNumber,
    /// Read the status word (address by firmware; reads the firmware first
    /// when the link does not know it).
    Status,
    /// Read the calibration coefficients (52 bytes from firmware 2.3 on and
    /// on DistoX-BLE, 48 before and on the A3).
    ReadCoefficients,
    /// Write a coefficient block; each write is checked against its reply.
    WriteCoefficients(CoefficientBlock),
    /// Read `len` bytes from `address`, four at a time (rounded up).
    ReadMemory {
        /// Start address.
        address: u16,
        /// Number of bytes.
        len: u16,
    },
}

/// The result of an operation.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum OperationOutput {
    /// The firmware version.
    Firmware(Firmware),
    /// The hardware version.
    Hardware(Hardware),
    /// The serial number.
    SerialNumber(u16),
    /// The status word, with the firmware it was read for.
    Status {
        /// The status.
        status: StatusWord,
        /// The firmware that chose the address.
        firmware: Firmware,
    },
    /// The coefficient block as read.
    Coefficients(CoefficientBlock),
    /// The coefficients were written and verified.
    CoefficientsWritten,
    /// Bytes read.
    Memory {
        /// Start address.
        address: u16,
        /// The bytes.
        data: Vec<u8>,
    },
}

/// Why a command or operation failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum OperationError {
    /// No reply after every attempt.
    #[error("no reply to {command:?} after {attempts} attempts")]
    Timeout {
        /// The command.
        command: Command,
        /// How many times it was sent.
        attempts: u32,
    },
    /// The read reply after a write does not hold what was written.
    #[error(
        "write at 0x{address:04x} did not take: wrote {written:02x?}, read back {read_back:02x?}"
    )]
    WriteMismatch {
        /// The address.
        address: u16,
        /// What was written.
        written: Vec<u8>,
        /// What the reply held.
        read_back: Vec<u8>,
    },
    /// The device answered with something that makes no sense.
    #[error("invalid reply: {0}")]
    Invalid(String),
}

/// What the link does next for an operation.
#[derive(Debug)]
pub(crate) enum OpStep {
    Next(Command),
    Done(OperationOutput),
    Failed(OperationError),
}

/// The smallest ATT MTU (BLE 4.0 default): 20 bytes per write or
/// notification.
pub const DEFAULT_ATT_MTU: u16 = 23;

/// The largest DistoX-BLE block read (`3D lo hi N`) whose reply
/// (`3D lo hi N data[N]`) fits one notification at `mtu`; a multiple of 4,
/// at most 124.
pub fn xble_read_chunk(mtu: u16) -> usize {
    let payload = (mtu.max(DEFAULT_ATT_MTU) as usize) - 3;
    ((payload - 4) / 4 * 4).min(124)
}

/// The largest DistoX-BLE block write whose frame
/// (`"data:" LEN 3E lo hi N data[N] CR LF`, 12 + N bytes) fits one write at
/// `mtu`; a multiple of 4, at most 124.
pub fn xble_write_chunk(mtu: u16) -> usize {
    let payload = (mtu.max(DEFAULT_ATT_MTU) as usize) - 3;
    ((payload - 12) / 4 * 4).min(124)
}

#[derive(Debug)]
enum Goal {
    Firmware,
    Hardware,
    Serial,
    StatusNeedFirmware,
    Status(Firmware),
    ReadRange {
        output: RangeOutput,
    },
    WriteWords {
        words: Vec<(u16, [u8; 4])>,
        next: usize,
    },
    WriteBlocks {
        blocks: Vec<(u16, Vec<u8>)>,
        next: usize,
    },
}

#[derive(Debug, Clone, Copy)]
enum RangeOutput {
    Coefficients,
    Memory,
}

/// An operation under way.
#[derive(Debug)]
pub(crate) struct OperationState {
    model: DeviceModel,
    mtu: u16,
    goal: Goal,
    start: u16,
    len: usize,
    data: Vec<u8>,
}

impl OperationState {
    /// Begins `op`, giving the first command; `Err` names a command the
    /// device does not support.
    pub(crate) fn start(
        op: Operation,
        model: DeviceModel,
        firmware: Option<Firmware>,
        mtu: u16,
    ) -> Result<(OperationState, Command), Command> {
        let (st, first) = Self::start_unchecked(op, model, firmware, mtu)?;
        if first.supported_by(model, firmware) {
            Ok((st, first))
        } else {
            Err(first)
        }
    }

    /// The command that reads `len` bytes at `address` on `model`.
    fn read_command(model: DeviceModel, mtu: u16, address: u16, len: usize) -> Command {
        if model == DeviceModel::XBle {
            Command::ReadBlock {
                address,
                len: len.clamp(4, xble_read_chunk(mtu)).div_ceil(4) as u8 * 4,
            }
        } else {
            Command::ReadMemory { address }
        }
    }

    fn start_unchecked(
        op: Operation,
        model: DeviceModel,
        firmware: Option<Firmware>,
        mtu: u16,
    ) -> Result<(OperationState, Command), Command> {
        let mut st = OperationState {
            model,
            mtu,
            goal: Goal::Firmware,
            start: 0,
            len: 0,
            data: Vec::new(),
        };
        let read = |a| Self::read_command(model, mtu, a, 4);
        let first = match op {
            Operation::FirmwareVersion => read(address::FIRMWARE),
            Operation::HardwareVersion => {
                if model == DeviceModel::A3 {
                    return Err(read(address::HARDWARE));
                }
                st.goal = Goal::Hardware;
                read(address::HARDWARE)
            }
            Operation::SerialNumber => {
                st.goal = Goal::Serial;
                read(address::SERIAL_NUMBER)
            }
            Operation::Status => match firmware {
                Some(f) => {
                    st.goal = Goal::Status(f);
                    read(f.status_address(model).ok_or(read(address::FIRMWARE))?)
                }
                None => {
                    st.goal = Goal::StatusNeedFirmware;
                    read(address::FIRMWARE)
                }
            },
            Operation::ReadCoefficients => {
                let len = coefficient_len(model, firmware);
                st.goal = Goal::ReadRange {
                    output: RangeOutput::Coefficients,
                };
                st.start = address::COEFFICIENTS;
                st.len = len;
                Self::read_command(model, mtu, address::COEFFICIENTS, len)
            }
            Operation::WriteCoefficients(block) => {
                // A linear block on a device that holds the non-linear part
                // too is padded with 0xFF (n = 0), so stale non-linear terms
                // are never left behind.
                let block = if block.as_bytes().len() == coefficients::LINEAR_LEN
                    && coefficient_len(model, firmware) == coefficients::FULL_LEN
                {
                    let mut b = block.as_bytes().to_vec();
                    b.extend([0xFF; 4]);
                    CoefficientBlock::from_bytes(&b).unwrap_or(block)
                } else {
                    block
                };
                if model == DeviceModel::XBle {
                    let chunk = xble_write_chunk(mtu);
                    let blocks: Vec<(u16, Vec<u8>)> = block
                        .as_bytes()
                        .chunks(chunk)
                        .enumerate()
                        .map(|(i, c)| (address::COEFFICIENTS + (i * chunk) as u16, c.to_vec()))
                        .collect();
                    let (address, data) = blocks[0].clone();
                    st.goal = Goal::WriteBlocks { blocks, next: 1 };
                    Command::WriteBlock { address, data }
                } else {
                    let words: Vec<_> = block.writes().collect();
                    let (a, d) = words[0];
                    st.goal = Goal::WriteWords { words, next: 1 };
                    Command::WriteMemory {
                        address: a,
                        data: d,
                    }
                }
            }
            Operation::ReadMemory { address, len } => {
                st.goal = Goal::ReadRange {
                    output: RangeOutput::Memory,
                };
                st.start = address;
                st.len = (len as usize).div_ceil(4) * 4;
                if st.len == 0 {
                    st.len = 4;
                }
                Self::read_command(model, mtu, address, st.len)
            }
        };
        Ok((st, first))
    }

    /// Digests the reply to the last command.
    pub(crate) fn on_reply(&mut self, addr: u16, data: &[u8]) -> OpStep {
        let word = || -> [u8; 4] {
            let mut w = [0u8; 4];
            w.copy_from_slice(&data[..4.min(data.len())]);
            w
        };
        match &mut self.goal {
            Goal::Firmware => {
                OpStep::Done(OperationOutput::Firmware(Firmware::from_memory(word())))
            }
            Goal::Hardware => {
                OpStep::Done(OperationOutput::Hardware(Hardware::from_memory(word())))
            }
            Goal::Serial => {
                let w = word();
                OpStep::Done(OperationOutput::SerialNumber(u16::from_le_bytes([
                    w[0], w[1],
                ])))
            }
            Goal::StatusNeedFirmware => {
                let f = Firmware::from_memory(word());
                match f.status_address(self.model) {
                    Some(a) => {
                        self.goal = Goal::Status(f);
                        OpStep::Next(Self::read_command(self.model, self.mtu, a, 4))
                    }
                    None => OpStep::Failed(OperationError::Invalid(format!(
                        "no status word on a {}",
                        self.model
                    ))),
                }
            }
            Goal::Status(f) => OpStep::Done(OperationOutput::Status {
                status: StatusWord::from_memory(self.model, word()),
                firmware: *f,
            }),
            Goal::ReadRange { output } => {
                let output = *output;
                self.data.extend_from_slice(data);
                if self.data.len() < self.len {
                    let next = addr.wrapping_add(data.len() as u16);
                    let left = self.len - self.data.len();
                    return OpStep::Next(Self::read_command(self.model, self.mtu, next, left));
                }
                self.data.truncate(self.len);
                let bytes = std::mem::take(&mut self.data);
                match output {
                    RangeOutput::Memory => OpStep::Done(OperationOutput::Memory {
                        address: self.start,
                        data: bytes,
                    }),
                    RangeOutput::Coefficients => match CoefficientBlock::from_bytes(&bytes) {
                        Ok(b) => OpStep::Done(OperationOutput::Coefficients(b)),
                        Err(e) => OpStep::Failed(OperationError::Invalid(e.to_string())),
                    },
                }
            }
            Goal::WriteWords { words, next } => {
                if let Some(&(a, d)) = words.get(*next) {
                    *next += 1;
                    OpStep::Next(Command::WriteMemory {
                        address: a,
                        data: d,
                    })
                } else {
                    OpStep::Done(OperationOutput::CoefficientsWritten)
                }
            }
            Goal::WriteBlocks { blocks, next } => {
                if let Some((a, d)) = blocks.get(*next).cloned() {
                    *next += 1;
                    OpStep::Next(Command::WriteBlock {
                        address: a,
                        data: d,
                    })
                } else {
                    OpStep::Done(OperationOutput::CoefficientsWritten)
                }
            }
        }
    }
}

/// How many coefficient bytes a device holds: 52 with the non-linear part
/// (firmware 2.3 and later, DistoX-BLE), 48 otherwise.
pub fn coefficient_len(model: DeviceModel, firmware: Option<Firmware>) -> usize {
    match model {
        DeviceModel::XBle => coefficients::FULL_LEN,
        DeviceModel::X310 if firmware.is_none_or(|f| f >= Firmware::new(2, 3)) => {
            coefficients::FULL_LEN
        }
        _ => coefficients::LINEAR_LEN,
    }
}
