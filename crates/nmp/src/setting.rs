//! Errors about a request's settings, with the settings as typed keys ([`SettingError`]).
//!
//! A request's field is spelled one way in the library (`max_samples`), another on the command
//! line (`--max-samples`) and in Python as the library's (`max_samples`). A message that names
//! settings holds them as keys beside its text ([`Message`]), so that each front end renders
//! them as its own flag or keyword from the type ([`SettingError::render`]), never by reading
//! them back out of the text; the library's own [`Display`](std::fmt::Display) writes them
//! between backticks (`` `max_samples` ``). The shape follows Clarabel's
//! `SettingsError::BadFieldValue(field)`: the field that is wrong is a value, not a word in a
//! sentence.
//!
//! ```
//! use nmp::setting::{SettingError, key};
//!
//! let e = SettingError::new("trials", key("trials") + " 5000: at most 1000");
//! assert_eq!(e.key(), "trials");
//! assert_eq!(e.to_string(), "`trials` 5000: at most 1000");
//! let flag = |k: &str| format!("--{}", k.replace('_', "-"));
//! assert_eq!(e.render(&flag), "--trials 5000: at most 1000");
//! ```

use std::fmt;
use std::ops::Add;

/// One piece of a [`Message`].
#[derive(Debug, Clone, PartialEq, Eq)]
enum Part {
    Text(String),
    Key(&'static str),
}

/// A message whose settings are keys: text and keys joined by `+` (`key("ts") + " must be
/// positive"`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Message(Vec<Part>);

/// The setting `name` (the request's field, as serde spells it) as a piece of a message.
pub fn key(name: &'static str) -> Message {
    Message(vec![Part::Key(name)])
}

/// Plain text as a piece of a message.
pub fn text(s: impl Into<String>) -> Message {
    Message(vec![Part::Text(s.into())])
}

impl Message {
    /// The text with each key written by `name`.
    pub fn render(&self, name: &dyn Fn(&str) -> String) -> String {
        self.0
            .iter()
            .map(|p| match p {
                Part::Text(t) => t.clone(),
                Part::Key(k) => name(k),
            })
            .collect()
    }

    /// The keys it names, in order.
    pub fn keys(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.0.iter().filter_map(|p| match p {
            Part::Key(k) => Some(*k),
            Part::Text(_) => None,
        })
    }
}

impl From<&str> for Message {
    fn from(s: &str) -> Self {
        text(s)
    }
}

impl From<String> for Message {
    fn from(s: String) -> Self {
        text(s)
    }
}

impl Add<Message> for Message {
    type Output = Message;
    fn add(mut self, rhs: Message) -> Message {
        self.0.extend(rhs.0);
        self
    }
}

impl Add<&str> for Message {
    type Output = Message;
    fn add(mut self, rhs: &str) -> Message {
        self.0.push(Part::Text(rhs.to_string()));
        self
    }
}

impl Add<String> for Message {
    type Output = Message;
    fn add(mut self, rhs: String) -> Message {
        self.0.push(Part::Text(rhs));
        self
    }
}

/// A request's setting (or a combination of them) that cannot be run: the key of the setting
/// that is wrong, and the message, which may name others.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SettingError {
    key: &'static str,
    message: Message,
}

impl SettingError {
    /// The error of the setting `key`, in the words of `message`.
    pub fn new(key: &'static str, message: Message) -> Self {
        SettingError { key, message }
    }

    /// The setting that is wrong (the request's field).
    pub fn key(&self) -> &'static str {
        self.key
    }

    /// Every setting the message names, in order.
    pub fn keys(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.message.keys()
    }

    /// The message with each setting written by `name` (the CLI: `--max-samples`; Python:
    /// `max_samples`).
    pub fn render(&self, name: &dyn Fn(&str) -> String) -> String {
        self.message.render(name)
    }
}

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&|k| format!("`{k}`")))
    }
}

impl std::error::Error for SettingError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_rendered_by_the_front_end_and_listed_in_order() {
        let e = SettingError::new(
            "max_samples",
            text("shorten the window (") + key("until") + ") or raise " + key("max_samples"),
        );
        let flag = |k: &str| format!("--{}", k.replace('_', "-"));
        assert_eq!(
            e.render(&flag),
            "shorten the window (--until) or raise --max-samples"
        );
        assert_eq!(
            e.to_string(),
            "shorten the window (`until`) or raise `max_samples`"
        );
        assert_eq!(e.keys().collect::<Vec<_>>(), ["until", "max_samples"]);
        assert_eq!(e.key(), "max_samples");
    }
}
