//! How a flat observation vector splits into named segments, each with its own encoder.
//!
//! An observation is `raw_dim` consecutive f32 values: segment after segment, in order. What
//! a segment's encoder does without parameters (pooling a scan into sectors) happens once, when
//! an observation enters the replay buffer or the policy, so that the buffer stays compact and
//! no gradient step pays for it again; the learned part runs in the networks. The values
//! after that fixed step are the *stored* observation, `stored_dim` values long.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SacError};

/// How sectors of a scan are reduced to one value each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pool {
    /// The smallest value of the sector (the nearest obstacle for a range scan).
    Min,
    /// The mean of the sector.
    Mean,
}

/// The encoder of one segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EncoderConfig {
    /// The values go to the trunk unchanged.
    Identity,
    /// A ReLU MLP with these hidden widths; its output is the last width.
    Mlp {
        /// Hidden widths, at least one.
        hidden: Vec<usize>,
    },
    /// Pool the segment into `sectors` consecutive sectors (fixed, at storage time), then a
    /// ReLU MLP with these widths (an empty list passes the pooled values on).
    Sectors {
        /// Number of sectors, at most the segment length. Sector `i` of `n` covers
        /// values `i * len / n .. (i + 1) * len / n`.
        sectors: usize,
        /// How a sector becomes one value.
        pool: Pool,
        /// Hidden widths of the MLP after pooling.
        hidden: Vec<usize>,
    },
    /// 1-D convolutions over the whole segment (no padding, ReLU after each), flattened into
    /// a ReLU MLP with these widths: the reference's scan encoder, best on a GPU.
    Conv1d {
        /// The convolution layers, first to last; the first reads one channel.
        layers: Vec<ConvLayer>,
        /// Hidden widths of the MLP after the convolutions.
        hidden: Vec<usize>,
    },
}

/// One layer of a [`EncoderConfig::Conv1d`] encoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvLayer {
    /// Output channels.
    pub channels: usize,
    /// Kernel width.
    pub kernel: usize,
    /// Stride.
    pub stride: usize,
}

impl ConvLayer {
    /// Output length for an input of `len` positions (0 when the kernel does not fit).
    pub fn output_len(&self, len: usize) -> usize {
        if len < self.kernel || self.stride == 0 {
            0
        } else {
            (len - self.kernel) / self.stride + 1
        }
    }
}

impl EncoderConfig {
    /// Values this encoder's segment occupies in a stored observation.
    pub fn stored_len(&self, raw_len: usize) -> usize {
        match self {
            Self::Sectors { sectors, .. } => *sectors,
            Self::Identity | Self::Mlp { .. } | Self::Conv1d { .. } => raw_len,
        }
    }

    /// Width of what enters the MLP part: the stored values, or the flattened convolution
    /// output.
    pub fn mlp_input_len(&self, raw_len: usize) -> usize {
        match self {
            Self::Conv1d { layers, .. } => {
                let (channels, len) = layers
                    .iter()
                    .fold((1, raw_len), |(_, len), l| (l.channels, l.output_len(len)));
                channels * len
            }
            _ => self.stored_len(raw_len),
        }
    }

    /// Width of the encoder's output.
    pub fn output_len(&self, raw_len: usize) -> usize {
        self.hidden()
            .last()
            .copied()
            .unwrap_or_else(|| self.mlp_input_len(raw_len))
    }

    /// Hidden widths of the MLP part (empty for none).
    pub fn hidden(&self) -> &[usize] {
        match self {
            Self::Identity => &[],
            Self::Mlp { hidden } | Self::Sectors { hidden, .. } | Self::Conv1d { hidden, .. } => {
                hidden
            }
        }
    }

    /// The convolution layers (empty for encoders without).
    pub fn conv_layers(&self) -> &[ConvLayer] {
        match self {
            Self::Conv1d { layers, .. } => layers,
            _ => &[],
        }
    }
}

/// One named segment of the observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Name, unique in the layout (for messages and checkpoints).
    pub name: String,
    /// Number of raw values.
    pub len: usize,
    /// Its encoder.
    pub encoder: EncoderConfig,
}

/// The observation layout: consecutive segments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObsLayout {
    /// The segments, in the order their values appear.
    pub segments: Vec<Segment>,
}

impl ObsLayout {
    /// A layout of one segment `"obs"` passed unchanged to the trunk.
    pub fn flat(len: usize) -> Self {
        Self {
            segments: vec![Segment {
                name: "obs".into(),
                len,
                encoder: EncoderConfig::Identity,
            }],
        }
    }

    /// Length of a raw observation.
    pub fn raw_dim(&self) -> usize {
        self.segments.iter().map(|s| s.len).sum()
    }

    /// Length of a stored observation (after the fixed pooling).
    pub fn stored_dim(&self) -> usize {
        self.segments
            .iter()
            .map(|s| s.encoder.stored_len(s.len))
            .sum()
    }

    /// Width of the concatenated encoder outputs that enter the trunk.
    pub fn encoded_dim(&self) -> usize {
        self.segments
            .iter()
            .map(|s| s.encoder.output_len(s.len))
            .sum()
    }

    /// Check names, lengths and encoder settings.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: String, message: &str| {
            Err(SacError::Config {
                source_name: "ObsLayout".into(),
                key,
                message: message.into(),
            })
        };
        if self.segments.is_empty() {
            return bad("segments".into(), "needs at least one segment");
        }
        for (i, s) in self.segments.iter().enumerate() {
            let key = format!("segments[{i}] ({})", s.name);
            if s.name.is_empty() || self.segments[..i].iter().any(|t| t.name == s.name) {
                return bad(key, "name must be non-empty and unique");
            }
            if s.len == 0 {
                return bad(key, "len must be at least 1");
            }
            if s.encoder.hidden().contains(&0) {
                return bad(key, "hidden widths must be at least 1");
            }
            match &s.encoder {
                EncoderConfig::Mlp { hidden } if hidden.is_empty() => {
                    return bad(key, "an mlp encoder needs at least one hidden width");
                }
                EncoderConfig::Sectors { sectors, .. } if *sectors == 0 || *sectors > s.len => {
                    return bad(key, "sectors must lie in 1..=len");
                }
                EncoderConfig::Conv1d { layers, .. }
                    if layers.is_empty()
                        || layers.iter().any(|l| l.channels * l.kernel * l.stride == 0)
                        || s.encoder.mlp_input_len(s.len) == 0 =>
                {
                    return bad(
                        key,
                        "conv1d needs layers with channels, kernel and stride >= 1 that fit the segment",
                    );
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Append the stored form of one raw observation to `out`.
    ///
    /// `raw` must be `raw_dim` long (checked by the callers).
    pub fn store_into(&self, raw: &[f32], out: &mut Vec<f32>) {
        let mut start = 0;
        for s in &self.segments {
            let values = &raw[start..start + s.len];
            start += s.len;
            match &s.encoder {
                EncoderConfig::Sectors { sectors, pool, .. } => {
                    for i in 0..*sectors {
                        let sector = &values[i * s.len / sectors..(i + 1) * s.len / sectors];
                        out.push(match pool {
                            Pool::Min => sector.iter().copied().fold(f32::INFINITY, f32::min),
                            Pool::Mean => sector.iter().sum::<f32>() / sector.len() as f32,
                        });
                    }
                }
                _ => out.extend_from_slice(values),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nav_like() -> ObsLayout {
        ObsLayout {
            segments: vec![
                Segment {
                    name: "scan".into(),
                    len: 8,
                    encoder: EncoderConfig::Sectors {
                        sectors: 3,
                        pool: Pool::Min,
                        hidden: vec![4],
                    },
                },
                Segment {
                    name: "state".into(),
                    len: 2,
                    encoder: EncoderConfig::Identity,
                },
            ],
        }
    }

    #[test]
    fn sectors_pool_uneven_splits() {
        let layout = nav_like();
        layout.validate().unwrap();
        assert_eq!(layout.raw_dim(), 10);
        assert_eq!(layout.stored_dim(), 5);
        assert_eq!(layout.encoded_dim(), 6);
        let mut out = Vec::new();
        layout.store_into(&[5., 1., 7., 3., 2., 9., 8., 4., 0.5, -1.], &mut out);
        // Sectors cover 0..2, 2..5, 5..8.
        assert_eq!(out, vec![1., 2., 4., 0.5, -1.]);
    }

    #[test]
    fn layout_from_toml_rejects_unknown_keys() {
        let good = r#"
            [[segments]]
            name = "scan"
            len = 512
            encoder = { kind = "sectors", sectors = 64, pool = "min", hidden = [128] }
            [[segments]]
            name = "state"
            len = 9
            encoder = { kind = "identity" }
        "#;
        let layout: ObsLayout = toml::from_str(good).unwrap();
        assert_eq!(layout.stored_dim(), 73);
        let bad = good.replace("pool = \"min\"", "pool = \"min\", width = 3");
        let err = toml::from_str::<ObsLayout>(&bad).unwrap_err().to_string();
        assert!(err.contains("width"), "{err}");
    }

    #[test]
    fn bad_sector_count_names_the_segment() {
        let mut layout = nav_like();
        layout.segments[0].encoder = EncoderConfig::Sectors {
            sectors: 9,
            pool: Pool::Mean,
            hidden: vec![],
        };
        let err = layout.validate().unwrap_err().to_string();
        assert!(err.contains("scan") && err.contains("sectors"), "{err}");
    }

    #[test]
    fn conv_encoder_sizes_follow_the_reference() {
        // Conv1d(1->32, k5, s2) -> Conv1d(32->32, k3, s2) on 512 beams: 32 x 126 = 4032.
        let encoder = EncoderConfig::Conv1d {
            layers: vec![
                ConvLayer {
                    channels: 32,
                    kernel: 5,
                    stride: 2,
                },
                ConvLayer {
                    channels: 32,
                    kernel: 3,
                    stride: 2,
                },
            ],
            hidden: vec![256],
        };
        assert_eq!(encoder.stored_len(512), 512);
        assert_eq!(encoder.mlp_input_len(512), 32 * 126);
        assert_eq!(encoder.output_len(512), 256);
        let too_short = ObsLayout {
            segments: vec![Segment {
                name: "scan".into(),
                len: 4,
                encoder,
            }],
        };
        assert!(too_short.validate().is_err());
    }
}
