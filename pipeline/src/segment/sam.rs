//! The SAM backend (cargo feature `sam`): candle-transformers' `segment_anything` (SAM ViT-B or
//! MobileSAM's tiny ViT) with weights from a local `.safetensors` file, and automatic mask
//! generation: a grid of point prompts on the pixels that show the object, three masks per
//! prompt, filtered by predicted IoU, stability score and size, then non-maximum suppression.
//!
//! Weights: the candle conversions of SAM ViT-B (`sam_vit_b_01ec64.safetensors`) and MobileSAM
//! (`mobile_sam-tiny-vitt.safetensors`) from the Hugging Face repository `lmz/candle-sam`.

use super::amg::{MaskProposal, mask_nms, prompt_grid, stability_score};
use super::{Segment, SegmentError, SegmentRegion, Segmentation, Segmenter, ViewMask, check_view};
use crate::view::NO_POINT;
use crate::{Object, PcaFrame, ViewImage};
use candle_core::{DType, Device, IndexOp as _, Tensor};
use candle_nn::{VarBuilder, VarMap};
use candle_transformers::models::segment_anything::sam::{IMAGE_SIZE, Sam};
use rand::SeedableRng as _;
use rand_distr::{Distribution as _, Normal};
use std::path::Path;

/// Which SAM model the weights are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamVariant {
    /// MobileSAM (tiny ViT image encoder).
    MobileSam,
    /// SAM with the ViT-B image encoder.
    VitB,
}

/// Automatic mask generation settings (SAM's defaults where it has them).
#[derive(Clone, Debug, PartialEq)]
pub struct SamOptions {
    /// Point prompts per side of the grid.
    pub points_per_side: usize,
    /// Smallest predicted IoU kept.
    pub pred_iou_threshold: f32,
    /// Smallest stability score kept.
    pub stability_threshold: f32,
    /// Logit offset of the stability score.
    pub stability_offset: f32,
    /// Masks overlapping a better one by more than this IoU are dropped.
    pub nms_iou_threshold: f32,
    /// Smallest mask, as a share of the object's pixels in the view.
    pub min_area_fraction: f32,
    /// At most this many views are segmented (the first ones).
    pub max_views: usize,
}

impl Default for SamOptions {
    fn default() -> Self {
        Self {
            points_per_side: 16,
            pred_iou_threshold: 0.86,
            stability_threshold: 0.92,
            stability_offset: 1.0,
            nms_iou_threshold: 0.7,
            min_area_fraction: 0.01,
            max_views: 2,
        }
    }
}

/// The SAM segmenter.
pub struct SamSegmenter {
    model: Sam,
    device: Device,
    /// Mask generation settings.
    pub options: SamOptions,
}

impl std::fmt::Debug for SamSegmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SamSegmenter")
            .field("options", &self.options)
            .finish()
    }
}

fn model_error(e: impl std::fmt::Display) -> SegmentError {
    SegmentError::Model(format!("SAM: {e}"))
}

fn build_model(vb: VarBuilder, variant: SamVariant) -> Result<Sam, SegmentError> {
    match variant {
        SamVariant::MobileSam => Sam::new_tiny(vb),
        SamVariant::VitB => Sam::new(768, 12, 12, &[2, 5, 8, 11], vb),
    }
    .map_err(|e| SegmentError::Model(format!("the weights do not fit {variant:?}: {e}")))
}

/// Every weight of `variant` filled with seeded random values (normal, mean 0, standard
/// deviation 0.05; the same seed gives the same weights). **For tests and benchmarks only**: the
/// masks mean nothing, but the shapes, and so the cost of a forward pass, are the real model's.
/// Save it with [`VarMap::save`] to get a `.safetensors` file that [`SamSegmenter::load`] reads.
pub fn random_var_map(variant: SamVariant, seed: u64) -> Result<VarMap, SegmentError> {
    let varmap = VarMap::new();
    build_model(
        VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
        variant,
    )?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0f32, 0.05).map_err(model_error)?;
    {
        let data = varmap
            .data()
            .lock()
            .map_err(|_| SegmentError::Model("SAM: poisoned weight map".to_owned()))?;
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let var = &data[name];
            let values: Vec<f32> = (0..var.elem_count())
                .map(|_| normal.sample(&mut rng))
                .collect();
            Tensor::from_vec(values, var.shape(), &Device::Cpu)
                .and_then(|t| var.set(&t))
                .map_err(model_error)?;
        }
    }
    Ok(varmap)
}

impl SamSegmenter {
    /// Loads weights from a `.safetensors` file; the error names the file.
    pub fn load(
        weights: &Path,
        variant: SamVariant,
        options: SamOptions,
    ) -> Result<Self, SegmentError> {
        let bytes = std::fs::read(weights).map_err(|e| {
            SegmentError::Model(format!(
                "cannot read SAM weights {}: {e}",
                weights.display()
            ))
        })?;
        let device = Device::Cpu;
        let vb =
            VarBuilder::from_buffered_safetensors(bytes, DType::F32, &device).map_err(|e| {
                SegmentError::Model(format!(
                    "{}: not a safetensors file: {e}",
                    weights.display()
                ))
            })?;
        Self::from_var_builder(vb, variant, options)
            .map_err(|e| SegmentError::Model(format!("{}: {e}", weights.display())))
    }

    /// Builds the model from a variable builder (weights already in memory).
    pub fn from_var_builder(
        vb: VarBuilder,
        variant: SamVariant,
        options: SamOptions,
    ) -> Result<Self, SegmentError> {
        Ok(Self {
            model: build_model(vb, variant)?,
            device: Device::Cpu,
            options,
        })
    }

    /// A segmenter with seeded random weights ([`random_var_map`]). **For tests and benchmarks
    /// only**: its masks mean nothing, but a forward pass costs what the real model's does.
    pub fn with_random_weights(
        variant: SamVariant,
        seed: u64,
        options: SamOptions,
    ) -> Result<Self, SegmentError> {
        let varmap = random_var_map(variant, seed)?;
        Self::from_var_builder(
            VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
            variant,
            options,
        )
    }

    /// The image encoder's output for one view (the first stage of [`Self::view_masks`], public
    /// so that it can be timed on its own). The view must be at most SAM's 1024 x 1024 input.
    pub fn image_embeddings(&self, view: &ViewImage) -> Result<Tensor, SegmentError> {
        check_view(view)?;
        let (w, h) = (view.width() as usize, view.height() as usize);
        if w > IMAGE_SIZE || h > IMAGE_SIZE {
            return Err(SegmentError::BadView {
                view: view.name.clone(),
                reason: format!("{w}x{h} is larger than SAM's {IMAGE_SIZE}x{IMAGE_SIZE}"),
            });
        }
        let rgb: Vec<u8> = view
            .rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let image = Tensor::from_vec(rgb, (h, w, 3), &self.device)
            .and_then(|t| t.permute((2, 0, 1)))
            .map_err(model_error)?;
        self.model.embeddings(&image).map_err(model_error)
    }

    /// The masks of one view after filtering and NMS.
    pub fn view_masks(&self, view: &ViewImage) -> Result<Vec<MaskProposal>, SegmentError> {
        let embeddings = self.image_embeddings(view)?;
        let (w, h) = (view.width() as usize, view.height() as usize);
        let shows = |x: usize, y: usize| view.point_id[y * w + x] != NO_POINT;
        let object_pixels = view.point_id.iter().filter(|&&id| id != NO_POINT).count();
        let min_area =
            ((self.options.min_area_fraction * object_pixels as f32).ceil() as usize).max(1);
        let mut proposals = Vec::new();
        for (px, py) in prompt_grid(self.options.points_per_side) {
            let (x, y) = (
                ((px * w as f64) as usize).min(w - 1),
                ((py * h as f64) as usize).min(h - 1),
            );
            if !shows(x, y) {
                continue;
            }
            let (low_res, iou) = self
                .model
                .forward_for_embeddings(&embeddings, h, w, &[(px, py, true)], true)
                .map_err(model_error)?;
            let logits = low_res
                .upsample_nearest2d(IMAGE_SIZE, IMAGE_SIZE)
                .and_then(|t| t.get(0))
                .and_then(|t| t.i((.., ..h, ..w)))
                .and_then(|t| t.to_dtype(DType::F32))
                .map_err(model_error)?;
            let masks: Vec<Vec<Vec<f32>>> = logits.to_vec3().map_err(model_error)?;
            let ious: Vec<f32> = iou
                .flatten_all()
                .and_then(|t| t.to_vec1())
                .map_err(model_error)?;
            for (m, mask_logits) in masks.iter().enumerate() {
                let flat: Vec<f32> = mask_logits.iter().flatten().copied().collect();
                let predicted = ious.get(m).copied().unwrap_or(0.0);
                let stability = stability_score(&flat, self.options.stability_offset);
                if predicted < self.options.pred_iou_threshold
                    || stability < self.options.stability_threshold
                {
                    continue;
                }
                let pixels: Vec<bool> = flat
                    .iter()
                    .enumerate()
                    .map(|(p, &v)| v > 0.0 && view.point_id[p] != NO_POINT)
                    .collect();
                let proposal = MaskProposal {
                    pixels,
                    score: (predicted * stability).clamp(0.0, 1.0),
                };
                if proposal.area() >= min_area {
                    proposals.push(proposal);
                }
            }
        }
        Ok(mask_nms(proposals, self.options.nms_iou_threshold))
    }
}

impl Segmenter for SamSegmenter {
    fn name(&self) -> &'static str {
        "sam"
    }

    fn segment(
        &self,
        _object: &Object,
        _frame: &PcaFrame,
        views: &[ViewImage],
    ) -> Result<Segmentation, SegmentError> {
        if views.is_empty() {
            return Err(SegmentError::NoViews("sam"));
        }
        let mut segments = Vec::new();
        for (vi, view) in views.iter().enumerate().take(self.options.max_views.max(1)) {
            for m in self.view_masks(view)? {
                segments.push(Segment {
                    region: SegmentRegion::Masks(vec![ViewMask {
                        view: vi,
                        pixels: m.pixels,
                        score: m.score,
                    }]),
                    hint: None,
                });
            }
        }
        Ok(Segmentation { segments })
    }
}
