//! Parameter lists: `"name" value` pairs resolved against declarations.

use std::sync::Arc;

use crate::args::{value_to_floats, value_to_ints, value_to_strings};
use crate::decl::{Decl, Declarations, Type};
use crate::error::ErrorKind;
use crate::value::{ParamValue, Value};

/// One parameter of a request: its name, its resolved declaration and its
/// values.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The bare name (`"Cs"` for `"varying color Cs"`).
    pub name: Arc<str>,
    /// Class, type and array length the values were read with.
    pub decl: Decl,
    /// Whether the token carried the declaration inline; the writer repeats
    /// it so that the output reads back the same way.
    pub inline: bool,
    /// The values, flat.
    pub value: ParamValue,
}

impl Param {
    /// The token as it should be written: the bare name, or the inline
    /// declaration followed by the name.
    pub fn token(&self) -> String {
        if self.inline {
            format!("{} {}", self.decl, self.name)
        } else {
            self.name.to_string()
        }
    }

    /// Builds a parameter from a token (a name or an inline declaration)
    /// and its value, checking type and length.
    pub fn resolve(
        token: &str,
        value: Value,
        decls: &Declarations,
        ncolor: usize,
    ) -> Result<Param, ErrorKind> {
        let (decl, name, inline) = resolve_token(token, decls)?;
        let value = convert(&name, decl, value, ncolor)?;
        Ok(Param { name, decl, inline, value })
    }
}

impl Declarations {
    /// The declaration of a token: an inline one (`"uniform float x"`) or
    /// the one `name` was declared with (or a standard one).
    pub fn resolve(&self, token: &str) -> Result<Decl, ErrorKind> {
        resolve_token(token, self).map(|(decl, _, _)| decl)
    }
}

/// Resolves a token to (declaration, bare name, whether it was inline).
pub(crate) fn resolve_token(token: &str, decls: &Declarations) -> Result<(Decl, Arc<str>, bool), ErrorKind> {
    if token.contains(char::is_whitespace) || token.contains('[') {
        match Decl::parse(token) {
            Some((decl, Some(name))) => Ok((decl, Arc::from(name), true)),
            _ => Err(ErrorKind::BadDeclaration(token.to_string())),
        }
    } else {
        match decls.lookup(token) {
            Some(decl) => Ok((decl, Arc::from(token), false)),
            None => Err(ErrorKind::UndeclaredParameter(token.to_string())),
        }
    }
}

pub(crate) fn type_error(name: &str, decl: Decl, found: String) -> ErrorKind {
    ErrorKind::ParameterType { name: name.to_string(), expected: decl.ty.name().to_string(), found }
}

pub(crate) fn convert(name: &str, decl: Decl, value: Value, ncolor: usize) -> Result<ParamValue, ErrorKind> {
    let pv = match decl.ty {
        Type::String => value_to_strings(value).map(ParamValue::Strs),
        Type::Integer => value_to_ints(value).map(ParamValue::Ints),
        _ => value_to_floats(value).map(ParamValue::Floats),
    };
    let pv = pv.map_err(|v| type_error(name, decl, v.describe()))?;
    check_length(name, decl, pv, ncolor)
}

/// Checks that the values make whole elements of the declared type.
#[inline]
pub(crate) fn check_length(name: &str, decl: Decl, pv: ParamValue, ncolor: usize) -> Result<ParamValue, ErrorKind> {
    let multiple = decl.element_size(ncolor);
    if multiple > 1 && pv.len() % multiple != 0 {
        return Err(ErrorKind::ParameterLength { name: name.to_string(), len: pv.len(), multiple });
    }
    Ok(pv)
}

/// Whether a float holds an integer that fits `i32` exactly.
pub(crate) fn is_integral(x: f32) -> bool {
    x.fract() == 0.0 && x >= i32::MIN as f32 && x <= i32::MAX as f32
}

/// The parameter list of a request, in the order given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamList(pub Vec<Param>);

impl ParamList {
    /// An empty list.
    pub fn new() -> Self {
        ParamList(Vec::new())
    }

    /// The parameter called `name`, if present.
    pub fn get(&self, name: &str) -> Option<&Param> {
        self.0.iter().find(|p| &*p.name == name)
    }

    /// The parameters in order.
    pub fn iter(&self) -> std::slice::Iter<'_, Param> {
        self.0.iter()
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}
