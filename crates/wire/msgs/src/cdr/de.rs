//! The CDR deserializer.

use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};

use super::{CdrError, ENCAPSULATION_HEADER_LEN};

/// Reads CDR from a body (the bytes after the encapsulation header).
pub(super) struct CdrDeserializer<'de> {
    input: &'de [u8],
    pos: usize,
    /// The error of a struct's field that did not fit at the end of the bytes (the
    /// struct ended there instead): the error to report if the struct then lacks a
    /// field without a default.
    cut: Option<CdrError>,
}

impl<'de> CdrDeserializer<'de> {
    pub(super) fn new(body: &'de [u8]) -> Self {
        CdrDeserializer { input: body, pos: 0, cut: None }
    }

    /// Offset in the whole buffer (header included) of body position `pos`.
    fn offset(pos: usize) -> usize {
        pos.saturating_add(ENCAPSULATION_HEADER_LEN)
    }

    fn remaining(&self) -> usize {
        self.input.len().saturating_sub(self.pos)
    }

    /// The truncation a struct's early end stands for, if one ended early.
    pub(super) fn take_cut(&mut self) -> Option<CdrError> {
        self.cut.take()
    }

    /// Checks that nothing but up to 3 bytes of zero padding (to a multiple
    /// of 4) is left.
    pub(super) fn finish(&self) -> Result<(), CdrError> {
        let rest = self.input.get(self.pos..).unwrap_or_default();
        let is_padding = rest.len() < 4 && self.input.len().is_multiple_of(4) && rest.iter().all(|&b| b == 0);
        if rest.is_empty() || is_padding {
            Ok(())
        } else {
            Err(CdrError::TrailingBytes { count: rest.len(), offset: Self::offset(self.pos) })
        }
    }

    /// Takes `n` bytes, failing with [`CdrError::TooShort`]; `start` is where
    /// the read began (before any padding already skipped).
    fn take(&mut self, n: usize, start: usize) -> Result<&'de [u8], CdrError> {
        let end = self.pos.checked_add(n);
        match end.and_then(|end| self.input.get(self.pos..end)) {
            Some(bytes) => {
                self.pos += n;
                Ok(bytes)
            }
            None => Err(CdrError::TooShort {
                needed: n.saturating_add(self.pos.saturating_sub(start)),
                offset: Self::offset(start),
                remaining: self.input.len().saturating_sub(start),
            }),
        }
    }

    /// Skips padding to a multiple of `N`, then reads `N` bytes.
    fn read<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let start = self.pos;
        let pad = (N - self.pos % N) % N;
        if pad > self.remaining() {
            return Err(CdrError::TooShort { needed: pad + N, offset: Self::offset(start), remaining: self.remaining() });
        }
        self.pos += pad;
        let bytes = self.take(N, start)?;
        match bytes.first_chunk::<N>() {
            Some(array) => Ok(*array),
            None => Err(CdrError::TooShort {
                needed: pad + N,
                offset: Self::offset(start),
                remaining: self.input.len().saturating_sub(start),
            }),
        }
    }

    fn read_u32(&mut self) -> Result<u32, CdrError> {
        self.read::<4>().map(u32::from_le_bytes)
    }

    /// Reads a `u32` length prefix and checks it against the bytes left.
    /// Returns the length and the offset of the prefix.
    fn read_len(&mut self, what: &'static str) -> Result<(u32, usize), CdrError> {
        let length = self.read_u32()?;
        let offset = Self::offset(self.pos.saturating_sub(4));
        let remaining = self.remaining();
        if usize::try_from(length).map_or(true, |len| len > remaining) {
            return Err(CdrError::LengthExceedsBuffer { what, length, offset, remaining });
        }
        Ok((length, offset))
    }

    fn read_str(&mut self) -> Result<&'de str, CdrError> {
        let (length, offset) = self.read_len("string")?;
        if length == 0 {
            // Not standard (the NUL is always counted), but some writers
            // send an empty string this way.
            return Ok("");
        }
        let start = self.pos;
        let bytes = self.take(length as usize, start)?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err(CdrError::StringNotNulTerminated { offset });
        };
        std::str::from_utf8(text).map_err(|source| CdrError::InvalidUtf8 { offset, source })
    }

    fn read_seq_len(&mut self) -> Result<usize, CdrError> {
        // Every CDR element takes at least one byte, so a count larger than
        // the bytes left cannot be right and is refused before any
        // allocation.
        let (count, _) = self.read_len("sequence")?;
        Ok(count as usize)
    }
}

macro_rules! deserialize_number {
    ($method:ident, $visit:ident, $ty:ty) => {
        fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            let bytes = self.read::<{ std::mem::size_of::<$ty>() }>()?;
            visitor.$visit(<$ty>::from_le_bytes(bytes))
        }
    };
}

impl<'de> de::Deserializer<'de> for &mut CdrDeserializer<'de> {
    type Error = CdrError;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("self-describing deserialization (CDR carries no type information)"))
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let byte = self.read::<1>()?;
        let offset = CdrDeserializer::offset(self.pos.saturating_sub(1));
        match byte {
            [0] => visitor.visit_bool(false),
            [1] => visitor.visit_bool(true),
            [value] => Err(CdrError::InvalidBool { value, offset }),
        }
    }

    deserialize_number!(deserialize_i8, visit_i8, i8);
    deserialize_number!(deserialize_i16, visit_i16, i16);
    deserialize_number!(deserialize_i32, visit_i32, i32);
    deserialize_number!(deserialize_i64, visit_i64, i64);
    deserialize_number!(deserialize_u8, visit_u8, u8);
    deserialize_number!(deserialize_u16, visit_u16, u16);
    deserialize_number!(deserialize_u32, visit_u32, u32);
    deserialize_number!(deserialize_u64, visit_u64, u64);
    deserialize_number!(deserialize_f32, visit_f32, f32);
    deserialize_number!(deserialize_f64, visit_f64, f64);

    fn deserialize_char<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("char"))
    }

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_borrowed_str(self.read_str()?)
    }

    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.deserialize_str(visitor)
    }

    fn deserialize_bytes<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let (length, _) = self.read_len("bytes")?;
        let start = self.pos;
        visitor.visit_borrowed_bytes(self.take(length as usize, start)?)
    }

    fn deserialize_byte_buf<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.deserialize_bytes(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("Option"))
    }

    fn deserialize_unit<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_unit()
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_unit()
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let count = self.read_seq_len()?;
        visitor.visit_seq(Counted { de: self, left: count, tail: false })
    }

    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, visitor: V) -> Result<V::Value, CdrError> {
        visitor.visit_seq(Counted { de: self, left: len, tail: false })
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        self.deserialize_tuple(len, visitor)
    }

    fn deserialize_map<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        let count = self.read_seq_len()?;
        visitor.visit_map(Counted { de: self, left: count, tail: false })
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        // A struct's fields may end early, at the end of the bytes: a message written
        // before fields were added at its end. Those fields then take their
        // `#[serde(default)]`; one without a default is serde's "invalid length" error.
        visitor.visit_seq(Counted { de: self, left: fields.len(), tail: true })
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        visitor.visit_enum(self)
    }

    fn deserialize_identifier<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        self.deserialize_u32(visitor)
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("ignored fields (CDR carries no type information)"))
    }

    fn is_human_readable(&self) -> bool {
        false
    }
}

/// Gives a visitor exactly `left` elements (or map entries).
struct Counted<'a, 'de> {
    de: &'a mut CdrDeserializer<'de>,
    left: usize,
    /// A struct's fields: one that starts where only padding is left, and does not
    /// fit, ends the sequence (`None`) instead of failing.
    tail: bool,
}

impl<'de> de::SeqAccess<'de> for Counted<'_, 'de> {
    type Error = CdrError;

    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, CdrError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        let start = self.de.pos;
        let at_end = self.de.input.get(start..).is_some_and(|rest| rest.len() < 4 && rest.iter().all(|&b| b == 0));
        match seed.deserialize(&mut *self.de) {
            Err(e @ (CdrError::TooShort { .. } | CdrError::LengthExceedsBuffer { .. })) if self.tail && at_end => {
                self.de.cut.get_or_insert(e);
                self.de.pos = start;
                self.left = 0;
                Ok(None)
            }
            other => other.map(Some),
        }
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

impl<'de> de::MapAccess<'de> for Counted<'_, 'de> {
    type Error = CdrError;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, CdrError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        seed.deserialize(&mut *self.de).map(Some)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, CdrError> {
        seed.deserialize(&mut *self.de)
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

impl<'de> de::EnumAccess<'de> for &mut CdrDeserializer<'de> {
    type Error = CdrError;
    type Variant = Self;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self), CdrError> {
        let index = self.read_u32()?;
        let value = seed.deserialize(index.into_deserializer())?;
        Ok((value, self))
    }
}

impl<'de> de::VariantAccess<'de> for &mut CdrDeserializer<'de> {
    type Error = CdrError;

    fn unit_variant(self) -> Result<(), CdrError> {
        Ok(())
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, CdrError> {
        seed.deserialize(self)
    }

    fn tuple_variant<V: Visitor<'de>>(self, len: usize, visitor: V) -> Result<V::Value, CdrError> {
        de::Deserializer::deserialize_tuple(self, len, visitor)
    }

    fn struct_variant<V: Visitor<'de>>(self, fields: &'static [&'static str], visitor: V) -> Result<V::Value, CdrError> {
        de::Deserializer::deserialize_tuple(self, fields.len(), visitor)
    }
}
