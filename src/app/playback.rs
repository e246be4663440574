//! The playhead: one canonical time for every clip shown, with play/pause, speed and loop.

/// Playback state. `time` runs over the canonical clip in canonical frames, 0..=`frames − 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Playback {
    pub playing: bool,
    pub time: f64,
    pub frames: usize,
    /// Canonical frames per second at speed 1 (the data's frame rate).
    pub fps: f64,
    pub speed: f64,
    pub looping: bool,
}

impl Default for Playback {
    fn default() -> Playback {
        Playback {
            playing: true,
            time: 0.0,
            frames: 1,
            fps: 30.0,
            speed: 1.0,
            looping: true,
        }
    }
}

impl Playback {
    pub fn last_frame(&self) -> f64 {
        self.frames.saturating_sub(1) as f64
    }

    /// Where the playhead is, as a fraction 0..=1 of the clip.
    pub fn fraction(&self) -> f64 {
        if self.frames > 1 {
            (self.time / self.last_frame()).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Advances by `dt` seconds; wraps when looping, else stops at the end.
    pub fn advance(&mut self, dt: f64) {
        if !self.playing || self.frames < 2 {
            return;
        }
        self.time += dt * self.fps * self.speed;
        let last = self.last_frame();
        if self.time > last {
            if self.looping {
                self.time %= last;
            } else {
                self.time = last;
                self.playing = false;
            }
        } else if self.time < 0.0 {
            self.time = if self.looping {
                last + self.time % last
            } else {
                0.0
            };
        }
    }

    /// Steps whole frames (negative: back), pausing.
    pub fn step(&mut self, frames: i64) {
        self.playing = false;
        let f = (self.time.round() as i64 + frames).clamp(0, self.frames as i64 - 1);
        self.time = f as f64;
    }

    pub fn home(&mut self) {
        self.time = 0.0;
    }

    pub fn end(&mut self) {
        self.time = self.last_frame();
    }

    /// Sets the clip length, keeping the playhead inside.
    pub fn set_frames(&mut self, frames: usize, fps: f64) {
        self.frames = frames.max(1);
        if fps > 0.0 {
            self.fps = fps;
        }
        self.time = self.time.clamp(0.0, self.last_frame());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loops_and_stops() {
        let mut p = Playback {
            frames: 11,
            fps: 10.0,
            ..Playback::default()
        };
        p.advance(1.5);
        assert!((p.time - 5.0).abs() < 1e-9, "{}", p.time);
        p.looping = false;
        p.advance(1.0);
        assert_eq!(p.time, 10.0);
        assert!(!p.playing);
        p.step(-3);
        assert_eq!(p.time, 7.0);
        p.step(100);
        assert_eq!(p.time, 10.0);
    }
}
