//! The writer's held audio and the muxing of transcoded packets: the parts of its audio path
//! that need none of the writer's state, a leaf that the writer and its audio methods
//! (`audio_out.rs`) both import.

use std::collections::VecDeque;

use ffmpeg::Rational;
use ffmpeg_next as ffmpeg;

use crate::video::error::VideoError;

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
