//! CDR as ROS 2 puts it on the wire and in bags: a 4-byte encapsulation header (`00 01 00 00`,
//! little-endian CDR), then the fields in `.msg` order, each aligned to its size from the start
//! of the payload.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

use crate::Error;

/// The message as a CDR payload with its header.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, Error> {
    let mut out = CDR_LE.to_vec();
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(Error::Payload)?;
    out.extend_from_slice(&body);
    Ok(out)
}

/// [`encode`] appended to `out`: one buffer can hold many messages, each from its own header
/// on (CDR aligns relative to the start of the payload, so any offset in `out` will do).
pub fn encode_into<T: Serialize>(out: &mut Vec<u8>, msg: &T) -> Result<(), Error> {
    out.extend_from_slice(&CDR_LE);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut *out, msg).map_err(Error::Payload)
}

/// [`encode_into`] for an observation, written by hand: the same bytes (a test holds it to the
/// serde encoder), with the `data` floats copied as one block instead of one serializer call
/// each. Observations are most of what a bag holds (a drone's is 903 floats).
pub fn encode_observation_into(out: &mut Vec<u8>, o: &crate::mcaa_msgs::AgentObservation) {
    let base = out.len() + CDR_LE.len();
    out.extend_from_slice(&CDR_LE);
    out.reserve(64 + o.header.frame_id.len() + o.agent_id.len() + 4 * o.data.len());
    // CDR aligns each primitive to its size, counted from the start of the payload.
    let align4 = |out: &mut Vec<u8>| {
        let pad = (4 - (out.len() - base) % 4) % 4;
        out.extend_from_slice(&[0u8; 3][..pad]);
    };
    let string = |out: &mut Vec<u8>, s: &str| {
        align4(out);
        out.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
        out.extend_from_slice(s.as_bytes());
        out.push(0);
    };
    out.extend_from_slice(&o.header.stamp.sec.to_le_bytes());
    out.extend_from_slice(&o.header.stamp.nanosec.to_le_bytes());
    string(out, &o.header.frame_id);
    string(out, &o.agent_id);
    out.push(o.species);
    align4(out);
    out.extend_from_slice(&o.step.to_le_bytes());
    out.extend_from_slice(&(o.data.len() as u32).to_le_bytes());
    for v in &o.data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.push(o.done as u8);
}

/// A message from a CDR payload with its header, big- or little-endian; any bytes give a message
/// or an error, never a panic.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    if bytes.len() < 4 {
        return Err(Error::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    let r = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(Error::Encapsulation(a, b)),
    };
    r.map(|(v, _)| v).map_err(Error::Payload)
}
