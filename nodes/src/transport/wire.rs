//! The message types a bag can carry over DDS, by name: the recorder subscribes to a discovered
//! topic of one of them, the player publishes one of them again. A type outside this list
//! (another package's) is skipped with a warning.

use crate::Error;
use crate::topics::{self, WireMessage};
use bags::{BagError, BagWriter};
use msgs::topics::SimStamped;
use ros2_client::{Node, Publisher, Subscription};
use std::time::Duration;

/// A subscription that writes what it takes into a bag.
pub trait Tap {
    /// Takes every waiting message into `bag`; the number taken.
    fn drain(&mut self, bag: &mut BagWriter) -> Result<usize, BagError>;
}

struct TypedTap<M: WireMessage> {
    topic: String,
    sub: Subscription<M>,
}

impl<M: WireMessage + SimStamped + 'static> Tap for TypedTap<M> {
    fn drain(&mut self, bag: &mut BagWriter) -> Result<usize, BagError> {
        let mut n = 0;
        loop {
            match self.sub.take() {
                Ok(Some((msg, _))) => {
                    bag.write(&self.topic, &msg, msg.sim_time())?;
                    n += 1;
                }
                Ok(None) => return Ok(n),
                Err(e) => tracing::warn!(topic = %self.topic, "undecodable sample: {e}"),
            }
        }
    }
}

/// A publisher of CDR bytes of one type.
pub trait Player {
    fn publish(&self, cdr: &[u8]) -> Result<(), Error>;
}

struct TypedPlayer<M: WireMessage> {
    publisher: Publisher<M>,
}

impl<M: WireMessage> Player for TypedPlayer<M> {
    fn publish(&self, cdr: &[u8]) -> Result<(), Error> {
        let msg: M = msgs::cdr::decode(cdr).map_err(|source| Error::Decode {
            type_name: M::TYPE_NAME,
            source,
        })?;
        topics::publish(&self.publisher, msg, Duration::from_secs(1))
    }
}

type TapMaker = fn(&mut Node, &str) -> Result<Box<dyn Tap>, Error>;
type PlayerMaker = fn(&mut Node, &str) -> Result<Box<dyn Player>, Error>;

fn tap<M: WireMessage + SimStamped + 'static>(
    node: &mut Node,
    topic: &str,
) -> Result<Box<dyn Tap>, Error> {
    Ok(Box::new(TypedTap::<M> {
        topic: topic.into(),
        sub: topics::subscription::<M>(node, topic)?,
    }))
}

fn player<M: WireMessage + 'static>(node: &mut Node, topic: &str) -> Result<Box<dyn Player>, Error> {
    Ok(Box::new(TypedPlayer::<M> {
        publisher: topics::publisher::<M>(node, topic)?,
    }))
}

/// (ROS type name, DDS type name, subscribe, publish) of every type of the interface's topics.
fn known() -> impl IntoIterator<Item = (&'static str, String, TapMaker, PlayerMaker)> {
    macro_rules! entry {
        ($t:ty) => {
            (
                <$t as msgs::RosMessage>::TYPE_NAME,
                <$t as msgs::RosMessage>::dds_type_name(),
                tap::<$t> as TapMaker,
                player::<$t> as PlayerMaker,
            )
        };
    }
    msgs::topic_types!(entry)
}

/// A recording subscription to `topic` of DDS type `dds_type`, if the type is known.
pub fn tap_for(
    node: &mut Node,
    topic: &str,
    dds_type: &str,
) -> Option<Result<Box<dyn Tap>, Error>> {
    known()
        .into_iter()
        .find(|k| k.1 == dds_type)
        .map(|k| (k.2)(node, topic))
}

/// A publisher on `topic` of ROS type `type_name` (`pkg/msg/Type`), if the type is known.
pub fn player_for(
    node: &mut Node,
    topic: &str,
    type_name: &str,
) -> Option<Result<Box<dyn Player>, Error>> {
    known()
        .into_iter()
        .find(|k| k.0 == type_name)
        .map(|k| (k.3)(node, topic))
}
