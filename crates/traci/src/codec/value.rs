//! The typed values TraCI exchanges.

use crate::constants::*;

/// A typed TraCI value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `0x07` unsigned byte.
    UByte(u8),
    /// `0x08` signed byte.
    Byte(i8),
    /// `0x09` 32-bit integer.
    Int(i32),
    /// `0x0B` double.
    Double(f64),
    /// `0x0C` string.
    String(String),
    /// `0x0E` string list.
    StringList(Vec<String>),
    /// `0x0F` compound: a list of typed values.
    Compound(Vec<Value>),
    /// `0x10` double list.
    DoubleList(Vec<f64>),
    /// `0x11` color, RGBA.
    Color([u8; 4]),
}

impl Value {
    /// The TraCI type tag of this value.
    pub fn type_tag(&self) -> u8 {
        match self {
            Value::UByte(_) => TYPE_UBYTE,
            Value::Byte(_) => TYPE_BYTE,
            Value::Int(_) => TYPE_INTEGER,
            Value::Double(_) => TYPE_DOUBLE,
            Value::String(_) => TYPE_STRING,
            Value::StringList(_) => TYPE_STRINGLIST,
            Value::Compound(_) => TYPE_COMPOUND,
            Value::DoubleList(_) => TYPE_DOUBLELIST,
            Value::Color(_) => TYPE_COLOR,
        }
    }

    /// A short name of the type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::UByte(_) => "ubyte",
            Value::Byte(_) => "byte",
            Value::Int(_) => "int",
            Value::Double(_) => "double",
            Value::String(_) => "string",
            Value::StringList(_) => "stringlist",
            Value::Compound(_) => "compound",
            Value::DoubleList(_) => "doublelist",
            Value::Color(_) => "color",
        }
    }

    /// The value of a `Double`.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(v) => Some(*v),
            _ => None,
        }
    }

    /// The value of an `Int` (or a widened `Byte`/`UByte`).
    pub fn as_i32(&self) -> Option<i32> {
        match self {
            Value::Int(v) => Some(*v),
            Value::Byte(v) => Some(i32::from(*v)),
            Value::UByte(v) => Some(i32::from(*v)),
            _ => None,
        }
    }

    /// The value of a `String`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The value of a `StringList`.
    pub fn as_string_list(&self) -> Option<&[String]> {
        match self {
            Value::StringList(v) => Some(v),
            _ => None,
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Double(v)
    }
}

impl From<i32> for Value {
    fn from(v: i32) -> Self {
        Value::Int(v)
    }
}

impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(v.to_owned())
    }
}

impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::String(v)
    }
}
