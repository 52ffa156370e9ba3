//! The [`RosMessage`] trait and `ros2msg` schema text.

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::cdr::{CdrError, from_cdr, to_cdr};

/// The line that separates definitions in a `ros2msg` schema: 80 `=`.
pub const SCHEMA_SEPARATOR: &str = "================================================================================";

/// A message type's name, `.msg` text and the types its fields use, enough
/// to write its `ros2msg` schema (as MCAP and rosbag2 store it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageSchema {
    /// Full ROS 2 type name, such as `sensor_msgs/msg/LaserScan`.
    pub type_name: &'static str,
    /// The `.msg` definition text.
    pub definition: &'static str,
    /// The message types its fields use directly (not transitively).
    pub dependencies: &'static [&'static MessageSchema],
}

impl MessageSchema {
    /// The name as a `ros2msg` schema's `MSG:` line writes it, without the
    /// `/msg/` part: `std_msgs/Header`.
    pub fn short_name(&self) -> String {
        self.type_name.replacen("/msg/", "/", 1)
    }

    /// Every message type this one uses, transitively, each once, depth
    /// first in field order.
    pub fn all_dependencies(&self) -> Vec<&'static MessageSchema> {
        fn visit(schema: &MessageSchema, seen: &mut Vec<&'static MessageSchema>) {
            for &dep in schema.dependencies {
                if !seen.iter().any(|s| s.type_name == dep.type_name) {
                    seen.push(dep);
                    visit(dep, seen);
                }
            }
        }
        let mut seen = Vec::new();
        visit(self, &mut seen);
        seen.retain(|s| s.type_name != self.type_name);
        seen
    }

    /// The `ros2msg` schema: this type's `.msg` text, then for each
    /// dependency a line of 80 `=`, a line `MSG: pkg/Name` and its text.
    pub fn schema_text(&self) -> String {
        let mut text = String::from(self.definition.trim_end());
        for dep in self.all_dependencies() {
            text.push('\n');
            text.push_str(SCHEMA_SEPARATOR);
            text.push_str("\nMSG: ");
            text.push_str(&dep.short_name());
            text.push('\n');
            text.push_str(dep.definition.trim_end());
        }
        text.push('\n');
        text
    }
}

/// A ROS 2 message type: its name, its `.msg` definition, and its CDR codec.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// Full ROS 2 type name, such as `sensor_msgs/msg/LaserScan`.
    const TYPE_NAME: &'static str;
    /// The `.msg` definition text (field order and types as in ROS 2).
    const DEFINITION: &'static str;
    /// The message types the fields use directly.
    const DEPENDENCIES: &'static [&'static MessageSchema];
    /// Name, definition and dependencies together.
    const SCHEMA: MessageSchema =
        MessageSchema { type_name: Self::TYPE_NAME, definition: Self::DEFINITION, dependencies: Self::DEPENDENCIES };

    /// The MCAP / rosbag2 `ros2msg` schema text; see [`MessageSchema::schema_text`].
    fn schema_text() -> String {
        Self::SCHEMA.schema_text()
    }

    /// CDR bytes, encapsulation header included; see [`to_cdr`](crate::to_cdr).
    ///
    /// # Errors
    /// As [`to_cdr`](crate::to_cdr).
    fn encode(&self) -> Result<Vec<u8>, CdrError> {
        to_cdr(self)
    }

    /// Decodes CDR bytes, encapsulation header included; see
    /// [`from_cdr`](crate::from_cdr).
    ///
    /// # Errors
    /// As [`from_cdr`](crate::from_cdr).
    fn decode(bytes: &[u8]) -> Result<Self, CdrError> {
        from_cdr(bytes)
    }
}

/// Implements [`RosMessage`] for a type: name, definition, direct dependencies.
macro_rules! ros_message {
    ($ty:ty, $name:literal, $definition:expr, [$($dep:ty),* $(,)?]) => {
        impl $crate::RosMessage for $ty {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str = $definition;
            const DEPENDENCIES: &'static [&'static $crate::MessageSchema] =
                &[$(&<$dep as $crate::RosMessage>::SCHEMA),*];
        }
    };
}
pub(crate) use ros_message;

/// serde for fixed-size arrays of any length (`float64[36]`): a tuple of
/// `N` elements, no length prefix. serde's own array impls stop at 32.
pub(crate) mod fixed_array {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};
    use serde::ser::{Serialize, SerializeTuple, Serializer};

    pub(crate) fn serialize<S: Serializer, T: Serialize, const N: usize>(
        array: &[T; N],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        let mut tuple = serializer.serialize_tuple(N)?;
        for element in array {
            tuple.serialize_element(element)?;
        }
        tuple.end()
    }

    pub(crate) fn deserialize<'de, D, T, const N: usize>(deserializer: D) -> Result<[T; N], D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de>,
    {
        struct ArrayVisitor<T, const N: usize>(PhantomData<T>);

        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for ArrayVisitor<T, N> {
            type Value = [T; N];

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "an array of {N} elements")
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
                let mut elements = Vec::with_capacity(N);
                for i in 0..N {
                    match seq.next_element()? {
                        Some(element) => elements.push(element),
                        None => return Err(de::Error::invalid_length(i, &self)),
                    }
                }
                if seq.next_element::<de::IgnoredAny>()?.is_some() {
                    return Err(de::Error::invalid_length(N + 1, &self));
                }
                elements.try_into().map_err(|v: Vec<T>| de::Error::invalid_length(v.len(), &self))
            }
        }

        deserializer.deserialize_tuple(N, ArrayVisitor::<T, N>(PhantomData))
    }
}
