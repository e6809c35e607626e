//! The live view's channels: topic names, schemas and encodings, and the set of one rig.
//!
//! Every rig has `/rigs/ID/samples` (protobuf `ckcm.v1.Sample`, the API's descriptor set
//! as schema), `/rigs/ID/events` (JSON, the recording's `ckcm.v1.RecordingEvent` schema),
//! `/rigs/ID/scene` (`foxglove.SceneUpdate`) and, for a remote rig, `/rigs/ID/link`
//! (JSON link statistics). The view's rig (`[foxglove] rig`, by default the first) has
//! the same channels again without the prefix: `/samples` and `/events` are the topics a
//! recording has, so the one layout (deploy/foxglove/ckcm-layout.json) reads a live
//! daemon and a recording alike. Each message is encoded once and logged to every one of
//! its channels that a client subscribed to.

use std::sync::Arc;

use foxglove::messages::SceneUpdate;
use foxglove::{
    ChannelBuilder, Context, Encode, FoxgloveError, PartialMetadata, RawChannel, Schema,
};

use crate::recorder::{EVENT_JSON_SCHEMA, EVENT_SCHEMA, SAMPLE_SCHEMA};

/// The last part of each topic.
pub mod leaf {
    /// Live samples.
    pub const SAMPLES: &str = "samples";
    /// Run events.
    pub const EVENTS: &str = "events";
    /// The scene of the CKCM.
    pub const SCENE: &str = "scene";
    /// Link statistics of a remote rig.
    pub const LINK: &str = "link";
}

/// The schema name of the link statistics.
pub const LINK_SCHEMA: &str = "ckcm.v1.LiveLink";

/// The JSON Schema of the link statistics messages (see `super::link`).
pub const LINK_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"ckcm.v1.LiveLink","type":"object","properties":{"rig_id":{"type":"string"},"address":{"type":"string","description":"the rig's address, host:port"},"mode":{"type":"string","description":"rig_clocked | lockstep"},"state":{"type":"string","description":"disconnected | connected | running | faulted"},"rig_time_s":{"type":["number","null"],"description":"the rig's time of its last STATE, s"},"status_bits":{"type":"integer"},"latch_reason":{"type":"integer"},"q_m":{"type":"array","items":{"type":["number","null"]}},"sessions":{"type":"integer"},"last_error":{"type":["string","null"]},"run_id":{"type":["string","null"],"description":"the run going on the rig"},"run":{"type":["object","null"],"description":"the run's link statistics (round trip p50/p99/max, STATEs received, missing, lost, duplicates, reordered, success rate)"}},"required":["rig_id","state"]}"#;

/// The topic of `leaf` for rig `rig_id`: `/rigs/{rig_id}/{leaf}`.
pub fn rig_topic(rig_id: &str, leaf: &str) -> String {
    format!("/rigs/{rig_id}/{leaf}")
}

/// The unprefixed topic of `leaf`, as a recording names it: `/{leaf}`.
pub fn view_topic(leaf: &str) -> String {
    format!("/{leaf}")
}

/// One kind of message of one rig: its channel, and the unprefixed one for the view's rig.
pub struct Outlet {
    channels: Vec<Arc<RawChannel>>,
}

impl Outlet {
    fn build(
        context: &Arc<Context>,
        topics: &[String],
        encoding: &str,
        schema: &Schema,
    ) -> Result<Self, FoxgloveError> {
        let channels = topics
            .iter()
            .map(|topic| {
                ChannelBuilder::new(topic.as_str())
                    .context(context)
                    .message_encoding(encoding)
                    .schema(schema.clone())
                    .build_raw()
            })
            .collect::<Result<_, _>>()?;
        Ok(Outlet { channels })
    }

    /// Whether a client is subscribed to any of its channels (else nothing is encoded).
    pub fn wanted(&self) -> bool {
        self.channels.iter().any(|c| c.has_sinks())
    }

    /// Logs the encoded `message` at `log_time_ns` to each subscribed channel; `false`
    /// when none was.
    pub fn log(&self, message: &[u8], log_time_ns: u64) -> bool {
        let mut sent = false;
        for channel in &self.channels {
            if channel.has_sinks() {
                channel.log_with_meta(
                    message,
                    PartialMetadata {
                        log_time: Some(log_time_ns),
                    },
                );
                sent = true;
            }
        }
        sent
    }

    /// Its topics.
    #[cfg(test)]
    pub fn topics(&self) -> impl Iterator<Item = &str> {
        self.channels.iter().map(|c| c.topic())
    }
}

/// The channels of one rig.
pub struct RigChannels {
    /// Live samples.
    pub samples: Outlet,
    /// Run events.
    pub events: Outlet,
    /// The scene.
    pub scene: Outlet,
    /// Link statistics (a remote rig only).
    pub link: Option<Outlet>,
}

impl RigChannels {
    /// Advertises the channels of rig `rig_id` on `context`; also unprefixed when it is
    /// the view's rig; `/link` only when it is `remote`.
    pub fn advertise(
        context: &Arc<Context>,
        rig_id: &str,
        view_rig: bool,
        remote: bool,
    ) -> Result<Self, FoxgloveError> {
        let topics = |leaf: &str| {
            let mut topics = vec![rig_topic(rig_id, leaf)];
            if view_rig {
                topics.push(view_topic(leaf));
            }
            topics
        };
        let sample_schema = Schema::new(SAMPLE_SCHEMA, "protobuf", ckcm_proto::FILE_DESCRIPTOR_SET);
        let event_schema = Schema::new(EVENT_SCHEMA, "jsonschema", EVENT_JSON_SCHEMA.as_bytes());
        let scene_schema = SceneUpdate::get_schema().expect("the SDK's SceneUpdate has a schema");
        let link = if remote {
            let link_schema = Schema::new(LINK_SCHEMA, "jsonschema", LINK_JSON_SCHEMA.as_bytes());
            Some(Outlet::build(
                context,
                &topics(leaf::LINK),
                "json",
                &link_schema,
            )?)
        } else {
            None
        };
        Ok(RigChannels {
            samples: Outlet::build(context, &topics(leaf::SAMPLES), "protobuf", &sample_schema)?,
            events: Outlet::build(context, &topics(leaf::EVENTS), "json", &event_schema)?,
            scene: Outlet::build(
                context,
                &topics(leaf::SCENE),
                &SceneUpdate::get_message_encoding(),
                &scene_schema,
            )?,
            link,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::{EVENTS_TOPIC, SAMPLES_TOPIC};

    #[test]
    fn the_unprefixed_topics_are_the_recordings() {
        assert_eq!(view_topic(leaf::SAMPLES), SAMPLES_TOPIC);
        assert_eq!(view_topic(leaf::EVENTS), EVENTS_TOPIC);
        assert_eq!(rig_topic("sim0", leaf::SCENE), "/rigs/sim0/scene");
    }

    #[test]
    fn a_rig_advertises_its_topics_and_the_view_rig_the_unprefixed_ones_too() {
        let context = Context::new();
        let sim = RigChannels::advertise(&context, "sim0", true, false).unwrap();
        assert_eq!(
            sim.samples.topics().collect::<Vec<_>>(),
            ["/rigs/sim0/samples", "/samples"]
        );
        assert_eq!(
            sim.scene.topics().collect::<Vec<_>>(),
            ["/rigs/sim0/scene", "/scene"]
        );
        assert!(sim.link.is_none());
        let lab = RigChannels::advertise(&context, "lab", false, true).unwrap();
        assert_eq!(
            lab.events.topics().collect::<Vec<_>>(),
            ["/rigs/lab/events"]
        );
        let link = lab.link.as_ref().unwrap();
        assert_eq!(link.topics().collect::<Vec<_>>(), ["/rigs/lab/link"]);
        // Nobody subscribed: nothing is wanted, nothing is sent.
        assert!(!sim.samples.wanted());
        assert!(!sim.samples.log(b"x", 0));
        let descriptor: serde_json::Value = serde_json::from_str(LINK_JSON_SCHEMA).unwrap();
        assert_eq!(descriptor["title"], LINK_SCHEMA);
        let scene = context.get_channel_by_topic("/scene").unwrap();
        assert_eq!(scene.schema().unwrap().name, "foxglove.SceneUpdate");
        assert_eq!(scene.message_encoding(), "protobuf");
    }
}
