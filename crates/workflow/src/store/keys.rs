//! The user's signing key in a project: the roster's key found in the key store, or one
//! made and registered by a `key` event; rotated and revoked.

use crate::error::WorkflowError;
use crate::event::{Event, EventKind};
use crate::sign;
use crate::state::KeyState;

use super::Workflow;

impl Workflow {
    /// The key `user` signs with in this project: the one the roster holds for them (its
    /// secret from the key store), or, where they have none yet, the store's current key
    /// (made now if there is none), which a `key` event registers before their next event.
    /// `Ok(true)`: that registration is still to be written.
    pub(super) fn ensure_signer(&mut self, user: &str) -> Result<bool, WorkflowError> {
        match self.state.signing.keys.get(user) {
            Some(KeyState::Revoked) => Err(WorkflowError::KeyRevoked { user: user.into() }),
            Some(KeyState::Active(k)) => {
                let k = *k;
                if self.signer.as_ref().map(|s| s.verifying_key().to_bytes()) != Some(k) {
                    self.signer = Some(self.keys.find(user, &k)?.ok_or_else(|| {
                        let ours = self
                            .keys
                            .keys(user)
                            .ok()
                            .and_then(|ks| ks.into_iter().find(|(_, r)| !r))
                            .map(|(s, _)| sign::key_hex(&s.verifying_key()))
                            .unwrap_or_else(|| "(none yet)".into());
                        WorkflowError::ForeignKey {
                            user: user.into(),
                            registered: sign::fingerprint(&k),
                            ours,
                            dir: self.keys.dir().join(user),
                        }
                    })?);
                }
                Ok(false)
            }
            None => {
                self.signer = Some(self.keys.current_or_new(user)?);
                Ok(true)
            }
        }
    }

    /// The public key (hex) this user signs with here, making one if there is none.
    pub fn signing_key_hex(&mut self) -> Result<String, WorkflowError> {
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        self.ensure_signer(&user)?;
        Ok(self
            .signer
            .as_ref()
            .map(|s| sign::key_hex(&s.verifying_key()))
            .unwrap_or_default())
    }

    /// Rotates the user's signing key: a new key is made and stored, a `key` event
    /// signed by the old key registers it, and the old key is kept as retired.
    pub fn rotate_key(&mut self) -> Result<Event, WorkflowError> {
        if let Some(why) = self.read_only() {
            return Err(why);
        }
        self.refresh()?;
        let user = self.user.clone().ok_or(WorkflowError::NoUser)?;
        if self.ensure_signer(&user)? {
            // No key registered yet: register one first, then rotate it.
            self.write(EventKind::Key {
                member: user.clone(),
                public: self
                    .signer
                    .as_ref()
                    .map(|s| sign::key_hex(&s.verifying_key())),
            })?;
        }
        let old = self
            .signer
            .as_ref()
            .map(|s| s.verifying_key().to_bytes())
            .ok_or(WorkflowError::NoUser)?;
        // A rotation that could not be written makes no key either.
        self.next_clock()?;
        let new = sign::generate().map_err(|why| WorkflowError::io(self.keys.dir(), why))?;
        self.keys.store(&user, &new)?;
        let event = self.write_one(
            &user,
            EventKind::Key {
                member: user.clone(),
                public: Some(sign::key_hex(&new.verifying_key())),
            },
        )?;
        self.keys.retire(&user, &old)?;
        self.signer = Some(new);
        Ok(event)
    }

    /// Registers (`Some(hex)`) or revokes (`None`) a member's key: the member's own
    /// revocation, or a maintainer's act for anyone.
    pub fn set_key(&mut self, member: &str, public: Option<&str>) -> Result<Event, WorkflowError> {
        self.write(EventKind::Key {
            member: member.into(),
            public: public.map(str::to_string),
        })
    }
}
