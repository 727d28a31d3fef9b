//! The writer's audio: packets are held until the video has reached their time, so that the
//! output's audio ends with its last video frame. The reader runs the audio up to a second ahead
//! of the video, and once a packet is in the muxer it cannot be taken back when the run stops
//! early (Ctrl-C, `--timeout`, a file whose video is cut off before its audio). Then each is
//! muxed unchanged or through its AAC transcoder.

use ffmpeg_next as ffmpeg;

use ffmpeg::Rescale;

use super::held::mux_transcoded;
use super::VideoWriter;
use crate::video::error::VideoError;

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
