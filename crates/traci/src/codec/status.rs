//! The status SUMO answers every command with.

use super::{Reader, Writer};
use crate::constants::*;
use crate::error::{Result, TraciError};

/// The status SUMO sends back for every command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    /// Id of the command this status answers.
    pub command: u8,
    /// `0x00` OK, `0x01` not implemented, `0xFF` error.
    pub result: u8,
    /// Description (empty when OK).
    pub description: String,
}

impl Status {
    /// Reads a status command: `len, cmd_id, u8 result, string description`.
    pub fn read(r: &mut Reader<'_>) -> Result<Status> {
        let (command, mut body) = r.command()?;
        let result = body.ubyte()?;
        let description = body.string()?;
        Ok(Status {
            command,
            result,
            description,
        })
    }

    /// Writes this status as a command (used by tests and fake servers).
    pub fn write(&self, w: &mut Writer) {
        w.command(self.command, |w| {
            w.ubyte(self.result).string(&self.description);
        });
    }

    /// `Ok(())` for an OK status, [`TraciError::Command`] for errors and "not implemented",
    /// [`TraciError::Protocol`] for unknown result codes.
    pub fn into_result(self) -> Result<()> {
        match self.result {
            RTYPE_OK => Ok(()),
            RTYPE_ERR => Err(TraciError::Command {
                command: self.command,
                description: self.description,
            }),
            RTYPE_NOTIMPLEMENTED => Err(TraciError::Command {
                command: self.command,
                description: format!("not implemented: {}", self.description),
            }),
            other => Err(TraciError::protocol(format!(
                "unknown status result 0x{other:02X} for command 0x{:02X}",
                self.command
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_results() {
        let ok = [7, 0xAB, 0x00, 0, 0, 0, 0];
        assert!(
            Status::read(&mut Reader::new(&ok))
                .unwrap()
                .into_result()
                .is_ok()
        );

        let mut w = Writer::new();
        w.command(0xA3, |w| {
            w.ubyte(RTYPE_ERR).string("Lane 'nope' is not known");
        });
        let status = Status::read(&mut Reader::new(w.as_bytes())).unwrap();
        assert_eq!(status.command, 0xA3);
        match status.into_result() {
            Err(TraciError::Command {
                command,
                description,
            }) => {
                assert_eq!(command, 0xA3);
                assert_eq!(description, "Lane 'nope' is not known");
            }
            other => panic!("{other:?}"),
        }

        let not_impl = [7, 0x42, 0x01, 0, 0, 0, 0];
        let err = Status::read(&mut Reader::new(&not_impl))
            .unwrap()
            .into_result()
            .unwrap_err();
        assert!(matches!(err, TraciError::Command { command: 0x42, .. }));

        let weird = [7, 0x42, 0x05, 0, 0, 0, 0];
        let err = Status::read(&mut Reader::new(&weird))
            .unwrap()
            .into_result()
            .unwrap_err();
        assert!(matches!(err, TraciError::Protocol(_)));

        for cut in 0..ok.len() {
            assert!(matches!(
                Status::read(&mut Reader::new(&ok[..cut])),
                Err(TraciError::Protocol(_))
            ));
        }
    }
}
