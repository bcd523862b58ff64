//! The factory of the simulated scopes, `mock::NAME`: render the scene once in this process,
//! then drive the mock over an in-memory link with the same driver a real scope of its dialect
//! gets.

use super::connection::{ConnectError, ConnectOptions, Connection};
use super::factory::{Listed, ScopeFactory};
use crate::device::resource::Resource;
use crate::device::scope::{Dialect, driver_for};
use crate::device::transport::Transport;
use crate::device::transport::memory::MemoryTransport;
use crate::mock::{MOCK_DEVICES, MockScope, MockSource};
use std::sync::Arc;

/// The mock scopes `tprf devices` lists.
pub struct MockFactory;

impl ScopeFactory for MockFactory {
    fn kind(&self) -> &'static str {
        "mock"
    }
    fn selects(&self, resource: &Resource) -> bool {
        matches!(resource, Resource::Mock { .. })
    }
    fn list(&self) -> Result<Vec<Listed>, String> {
        Ok(MOCK_DEVICES
            .iter()
            .map(|(name, what)| Listed {
                resource: format!("mock::{name}"),
                description: (*what).to_string(),
            })
            .collect())
    }
    fn open(
        &self,
        resource: &Resource,
        options: &ConnectOptions,
    ) -> Result<Connection, ConnectError> {
        let Resource::Mock { name } = resource else {
            return Err(ConnectError::WrongFactory {
                resource: resource.to_string(),
                kind: self.kind(),
            });
        };
        // `mock::rigol-ds1000z` as listed, or the dialect alone (`mock::rigol`).
        let lower = name.to_ascii_lowercase();
        let dialect = Dialect::ALL
            .into_iter()
            .find(|d| lower.starts_with(d.name()))
            .ok_or_else(|| ConnectError::UnknownMock { name: name.clone() })?;
        // The memory depth asked of the mock is its instrument's to refuse, before anything
        // is rendered or sent.
        crate::device::scope::limits::limits(dialect).check_points(options.mock_record_points)?;
        let mut source = MockSource::from_scene(options.mock_scene.as_deref(), options.mock_seed)?;
        if let Some(rig) = options.mock_rig {
            source = source.with_rig(rig);
        }
        let source = Arc::new(source);
        let provenance = source.provenance.clone();
        let mut scope = MockScope::new(dialect, source, options.mock_record_points);
        if let Some(v) = options.mock_volts_per_div {
            scope = scope.with_power_on_scale(v);
        }
        if let Some(line) = &options.mock_trigger_line {
            scope = scope.with_trigger_line(line.clone());
        }
        let canonical = resource.to_string();
        let mut transport = MemoryTransport::new(scope, canonical.clone());
        let _ = transport.set_timeout(options.io_timeout);
        let mut scope = driver_for(dialect, transport);
        let identity = scope.identify()?;
        Ok(Connection {
            scope,
            identity,
            resource: canonical,
            simulated: Some(provenance),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::resource::parse;

    /// Through the factory itself; that `connect` routes every listed mock here is the
    /// registry's test.
    fn open(text: &str, options: &ConnectOptions) -> Result<Connection, ConnectError> {
        MockFactory.open(&parse(text)?, options)
    }

    #[test]
    fn every_listed_mock_opens_and_together_they_speak_every_dialect() {
        let options = ConnectOptions {
            mock_record_points: 100,
            ..ConnectOptions::default()
        };
        let mut dialects = Vec::new();
        for entry in MockFactory.list().unwrap() {
            let connection = open(&entry.resource, &options)
                .unwrap_or_else(|e| panic!("{}: {e}", entry.resource));
            assert_eq!(connection.resource, entry.resource);
            assert!(connection.simulated.is_some());
            dialects.push(connection.scope.dialect());
        }
        dialects.sort_by_key(|d| d.name());
        let mut all = Dialect::ALL.to_vec();
        all.sort_by_key(|d| d.name());
        assert_eq!(dialects, all);
    }

    #[test]
    fn an_unknown_mock_is_refused_with_the_listed_names() {
        let Err(err) = open("mock::nosuch", &ConnectOptions::default()) else {
            panic!("mock::nosuch opened");
        };
        let message = err.to_string();
        for (name, _) in MOCK_DEVICES {
            assert!(message.contains(&format!("mock::{name}")), "{message}");
        }
    }
}
