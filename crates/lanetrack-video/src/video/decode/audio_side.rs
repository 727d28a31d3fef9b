//! The reader's audio: a second demuxer on the same file, kept a little ahead of the video, so
//! the video never waits on the audio or stops where it stops (see the module above).

use ffmpeg_next as ffmpeg;

use super::continuity::Continuity;
use super::reader::{AudioDemuxer, AudioSide, VideoReader, MAX_CONSECUTIVE_READ_ERRORS};
use crate::video::log;
use crate::video::stream::set_discard;

impl VideoReader {
    /// Open the audio's own demuxer, or fall back to reading it with the video.
    pub(super) fn start_audio(&mut self) {
        match self.open_audio_demuxer() {
            Some(a) => {
                let video = self.stream_index;
                set_discard(&mut self.input, |i| i == video);
                self.audio = AudioSide::Split(Box::new(a));
            }
            None => self.audio = AudioSide::Shared,
        }
    }

    fn open_audio_demuxer(&self) -> Option<AudioDemuxer> {
        let _opening = log::opening();
        let input = ffmpeg::format::input(&self.path).ok();
        // Lines logged by this second open are not about anything the user asked for.
        log::clear();
        let mut input = input?;
        // The same file opened again has the same streams; checked anyway, since the writer
        // maps audio packets to its streams by index.
        let mut time_bases = Vec::new();
        for &i in &self.info.audio_streams {
            let (a, b) = (input.stream(i)?, self.input.stream(i)?);
            if a.parameters().id() != b.parameters().id() {
                return None;
            }
            time_bases.push((i, a.time_base()));
        }
        let audio = &self.info.audio_streams;
        set_discard(&mut input, |i| audio.contains(&i));
        Some(AudioDemuxer {
            input,
            time_bases,
            last_s: f64::NEG_INFINITY,
            done: false,
            read_errors: 0,
            continuity: Continuity::default(),
        })
    }

    /// After a seek: the audio's jump is wanted too.
    pub(super) fn audio_continuity_reset(&mut self) {
        if let AudioSide::Split(a) = &mut self.audio {
            a.continuity.reset();
        }
    }

    /// Hand over audio packets until the audio is `until_s` seconds in (or ends). Audio trouble
    /// is a warning: it never stops the video.
    pub(super) fn pump_audio(&mut self, until_s: f64, on_audio: &mut dyn FnMut(ffmpeg::Packet)) {
        let AudioSide::Split(a) = &mut self.audio else {
            return;
        };
        while !a.done && a.last_s <= until_s {
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut a.input) {
                Ok(()) => {
                    a.read_errors = 0;
                    let Some(&(_, tb)) = a.time_bases.iter().find(|(i, _)| *i == packet.stream())
                    else {
                        continue;
                    };
                    a.continuity.fix(&mut packet, tb);
                    if let Some(t) = packet.dts().or(packet.pts()) {
                        a.last_s = a.last_s.max(t as f64 * f64::from(tb));
                    }
                    on_audio(packet);
                }
                Err(ffmpeg::Error::Eof) => a.done = true,
                Err(e) => {
                    a.read_errors += 1;
                    if a.read_errors >= MAX_CONSECUTIVE_READ_ERRORS {
                        a.done = true;
                        let at = if a.last_s.is_finite() {
                            format!("after {:.2} s", a.last_s.max(0.0))
                        } else {
                            "from the start".to_string()
                        };
                        self.warnings.push(format!(
                            "audio could not be read {at} ({e}); the video goes on without it"
                        ));
                    }
                }
            }
        }
    }
}
