//! The message log: info and errors from loads, builds and exports, shown in the bottom panel
//! and (errors) as toasts.

/// How serious a message is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Error,
}

/// One message.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub level: Level,
    pub text: String,
    pub at: std::time::Instant,
}

/// All messages of the session (the newest last).
#[derive(Clone, Debug, Default)]
pub struct Log {
    pub messages: Vec<Message>,
}

impl Log {
    pub fn info(&mut self, text: impl Into<String>) {
        self.push(Level::Info, text.into());
    }

    /// Logs an error: a message or any error's `Display` (an [`crate::app::AppError`]).
    pub fn error(&mut self, text: impl std::fmt::Display) {
        self.push(Level::Error, text.to_string());
    }

    fn push(&mut self, level: Level, text: String) {
        self.messages.push(Message {
            level,
            text,
            at: std::time::Instant::now(),
        });
        if self.messages.len() > 500 {
            self.messages.remove(0);
        }
    }

    /// Errors younger than `seconds` (for toasts).
    pub fn recent_errors(&self, seconds: f64) -> impl Iterator<Item = &Message> {
        self.messages
            .iter()
            .filter(move |m| m.level == Level::Error && m.at.elapsed().as_secs_f64() < seconds)
    }

    pub fn last(&self) -> Option<&Message> {
        self.messages.last()
    }
}
