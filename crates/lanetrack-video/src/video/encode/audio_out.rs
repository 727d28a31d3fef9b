//! The writer's audio: packets are held until the video has reached their time, so that the
//! output's audio ends with its last video frame. The reader runs the audio up to a second ahead
//! of the video, and once a packet is in the muxer it cannot be taken back when the run stops
//! early (Ctrl-C, `--timeout`, a file whose video is cut off before its audio). Then each is
//! muxed unchanged or through its AAC transcoder.

use std::collections::VecDeque;

use ffmpeg::{Rational, Rescale};
use ffmpeg_next as ffmpeg;

use super::VideoWriter;
use crate::video::VideoError;

impl VideoWriter {
    /// Take one audio packet of the input, to be muxed unchanged or as AAC once the video has
    /// reached its time (ignored if its stream is not kept). Audio from before the first video
    /// frame is dropped, and so is audio that starts after the last one.
    ///
    /// # Errors
    /// The muxer fails to write. Trouble decoding or encoding the audio is a warning instead
    /// ([`Self::warnings`]): that stream is dropped from there on, the video goes on.
    pub fn write_audio(&mut self, packet: ffmpeg::Packet) -> Result<(), VideoError> {
        let Some(map) = self.audio.iter().find(|a| a.in_index == packet.stream()) else {
            return Ok(());
        };
        let start_s = packet
            .pts()
            .or(packet.dts())
            .map_or(f64::NEG_INFINITY, |t| t as f64 * f64::from(map.in_tb));
        if let Some(oldest) = self.held.push(start_s, packet) {
            // Over the bound: the video has stopped coming. Before the first frame the oldest
            // audio is long before the video; after it, it is written as it is.
            if self.origin.is_some() {
                self.mux_audio(oldest)?;
            }
        }
        self.release_audio(self.video_s)
    }

    /// Mux the held audio that starts before `until_s` (input timeline).
    pub(super) fn release_audio(&mut self, until_s: f64) -> Result<(), VideoError> {
        while let Some(p) = self.held.pop_before(until_s) {
            self.mux_audio(p)?;
        }
        Ok(())
    }

    /// Mux one audio packet of the input, unchanged or as AAC; the output's start is known.
    fn mux_audio(&mut self, mut packet: ffmpeg::Packet) -> Result<(), VideoError> {
        let (Some(origin), Some(k)) = (
            self.origin,
            self.audio
                .iter()
                .position(|a| a.in_index == packet.stream()),
        ) else {
            return Ok(());
        };
        let map = &mut self.audio[k];
        if map.failed {
            return Ok(());
        }
        let shift = origin.rescale(self.in_tb, map.in_tb);
        packet.set_pts(packet.pts().map(|t| t - shift));
        packet.set_dts(packet.dts().map(|t| t - shift));
        let (octx, path) = (&mut self.octx, &self.path);
        let (out_index, in_tb, out_tb) = (map.out_index, map.in_tb, map.out_tb);
        let Some(t) = map.transcode.as_mut() else {
            if packet.pts().is_some_and(|t| t < 0) {
                // Before the first frame: the output starts there.
                return Ok(());
            }
            packet.rescale_ts(in_tb, out_tb);
            packet.set_stream(out_index);
            packet.set_position(-1);
            return packet
                .write_interleaved(octx)
                .map_err(|e| VideoError::ffmpeg(path, "write audio packet", e));
        };
        let enc_tb = t.time_base();
        let r = mux_transcoded(path, octx, (enc_tb, out_tb, out_index), |out| {
            t.push(&packet, in_tb, out)
        })?;
        if let Err(why) = r {
            map.failed = true;
            let n = map.in_index;
            self.warnings.push(format!(
                "audio stream {n}: {why}; the rest of it is dropped"
            ));
        }
        Ok(())
    }

    /// Write the audio that starts before the end of the last frame, cut the encoded audio at
    /// that end, and drop the rest: the output's audio ends with its video.
    pub(super) fn end_audio(&mut self) -> Result<(), VideoError> {
        let Some(origin) = self.origin else {
            return Ok(());
        };
        let end_s = self.video_s + self.frame_step_s;
        let origin_s = origin as f64 * f64::from(self.in_tb);
        for t in self.audio.iter_mut().filter_map(|a| a.transcode.as_mut()) {
            t.end_at(end_s - origin_s);
        }
        self.release_audio(end_s)?;
        self.held.clear();
        Ok(())
    }
}

/// Run one step of an audio transcode (`step` gets the sink for its encoded packets) and mux
/// what it encodes with [`write_encoded_audio`]; `(enc_tb, out_tb, index)` as there. A muxer
/// failure is the output's and fails the run (`Err`); a decode or encode failure is only the
/// stream's (`Ok(Err(why))`, for a warning).
pub(super) fn mux_transcoded(
    path: &std::path::Path,
    octx: &mut ffmpeg::format::context::Output,
    (enc_tb, out_tb, index): (Rational, Rational, usize),
    step: impl FnOnce(&mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>) -> Result<(), String>,
) -> Result<Result<(), String>, VideoError> {
    let mut mux_error = None;
    let r = step(&mut |p| {
        write_encoded_audio(p, enc_tb, out_tb, index, octx).map_err(|e| {
            mux_error
                .insert(VideoError::ffmpeg(path, "write audio packet", e))
                .to_string()
        })
    });
    match mux_error {
        Some(e) => Err(e),
        None => Ok(r),
    }
}

/// Mux one packet from an AAC encoder (time base `enc_tb`) as output stream `index`.
fn write_encoded_audio(
    packet: &mut ffmpeg::Packet,
    enc_tb: Rational,
    out_tb: Rational,
    index: usize,
    octx: &mut ffmpeg::format::context::Output,
) -> Result<(), ffmpeg::Error> {
    packet.rescale_ts(enc_tb, out_tb);
    packet.set_stream(index);
    packet.set_position(-1);
    packet.write_interleaved(octx)
}

/// Packets held at most. The reader keeps the audio about a second ahead of the video, plus the
/// frames in flight between reader and writer; this is ten seconds of ADPCM IMA4 (750 packets/s,
/// the densest audio dashcams write), so it is reached only when the video stops coming (a
/// video stream that ends long before its audio).
const MAX_HELD_PACKETS: usize = 8192;
/// Bytes held at most: 32 MB is over two minutes of 48 kHz stereo PCM.
const MAX_HELD_BYTES: usize = 32 << 20;

/// A first-in first-out queue of audio packets, each with its start time (seconds on the
/// input's timeline; `-inf` when it has none, so it goes out at once).
#[derive(Default)]
pub(super) struct HeldAudio {
    packets: VecDeque<(f64, ffmpeg::Packet)>,
    bytes: usize,
}

impl HeldAudio {
    /// Hold `packet`, starting at `start_s`. Returns the oldest packet when the queue is over its
    /// bounds: the caller writes or drops it.
    pub(super) fn push(&mut self, start_s: f64, packet: ffmpeg::Packet) -> Option<ffmpeg::Packet> {
        self.bytes += packet.size();
        self.packets.push_back((start_s, packet));
        if self.packets.len() > MAX_HELD_PACKETS || self.bytes > MAX_HELD_BYTES {
            self.pop()
        } else {
            None
        }
    }

    /// The oldest packet, if it starts before `until_s`.
    pub(super) fn pop_before(&mut self, until_s: f64) -> Option<ffmpeg::Packet> {
        match self.packets.front() {
            Some(&(start, _)) if start < until_s => self.pop(),
            _ => None,
        }
    }

    /// Drop everything held (what starts after the last video frame).
    pub(super) fn clear(&mut self) -> usize {
        let n = self.packets.len();
        self.packets.clear();
        self.bytes = 0;
        n
    }

    fn pop(&mut self) -> Option<ffmpeg::Packet> {
        let (_, p) = self.packets.pop_front()?;
        self.bytes -= p.size();
        Some(p)
    }
}
