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

fn player<M: WireMessage + 'static>(
    node: &mut Node,
    topic: &str,
) -> Result<Box<dyn Player>, Error> {
    Ok(Box::new(TypedPlayer::<M> {
        publisher: topics::publisher::<M>(node, topic)?,
    }))
}

/// One type of the interface's topics: its names, and how to subscribe and publish it.
pub struct Known {
    ros_type: &'static str,
    dds_type: String,
    tap: TapMaker,
    player: PlayerMaker,
}

/// The entry of every type in `msgs::topic_types!` that `pick` accepts, the first.
fn known(pick: impl Fn(&Known) -> bool) -> Option<Known> {
    macro_rules! entry {
        ($t:ty) => {
            Known {
                ros_type: <$t as msgs::RosMessage>::TYPE_NAME,
                dds_type: <$t as msgs::RosMessage>::dds_type_name(),
                tap: tap::<$t>,
                player: player::<$t>,
            }
        };
    }
    msgs::topic_types!(entry).into_iter().find(pick)
}

/// The entry of DDS type `dds_type` (`pkg::msg::dds_::Type_`), if the type is known.
pub fn by_dds_type(dds_type: &str) -> Option<Known> {
    known(|k| k.dds_type == dds_type)
}

/// The entry of ROS type `type_name` (`pkg/msg/Type`), if the type is known.
pub fn by_type_name(type_name: &str) -> Option<Known> {
    known(|k| k.ros_type == type_name)
}

impl Known {
    /// A subscription to `topic` that records what it takes.
    pub fn tap(&self, node: &mut Node, topic: &str) -> Result<Box<dyn Tap>, Error> {
        (self.tap)(node, topic)
    }

    /// A publisher on `topic` of CDR bytes.
    pub fn player(&self, node: &mut Node, topic: &str) -> Result<Box<dyn Player>, Error> {
        (self.player)(node, topic)
    }
}
