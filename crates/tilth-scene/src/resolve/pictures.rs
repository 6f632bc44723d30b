//! `[output.pictures]`: which particle-field pictures, when, and how large.

use super::{Ctx, R};
use crate::scenario::{PictureMap, PictureView, PicturesDef};
use crate::schema::RawPictures;
use crate::stalk::StalkDef;
use toml::Spanned;

/// Default share of soil particles highlighted as high-force ones.
pub const DEFAULT_HIGH_FORCE_SHARE: f64 = 0.05;
/// Default thickness of the side and front sections [m]: five 10 mm soil spheres.
pub const DEFAULT_SECTION_THICKNESS: f64 = 0.05;
/// Default plot width [px].
pub const DEFAULT_PICTURE_WIDTH: u32 = 1000;

const KEY: &str = "output.pictures";

impl Ctx<'_> {
    pub(crate) fn pictures(
        &self,
        raw: Option<&Spanned<RawPictures>>,
        stalks: &[StalkDef],
    ) -> R<Option<PicturesDef>> {
        let has_stalks = !stalks.is_empty();
        let default_maps = if has_stalks {
            vec![PictureMap::StalkSpeed, PictureMap::SoilForce]
        } else {
            vec![PictureMap::SoilForce]
        };
        let Some(raw) = raw else {
            return Ok(has_stalks.then(|| PicturesDef {
                at_cuts: true,
                at_end: true,
                times: Vec::new(),
                maps: default_maps,
                views: vec![PictureView::Top, PictureView::Side],
                pixel: None,
                width: DEFAULT_PICTURE_WIDTH,
                high_force_share: DEFAULT_HIGH_FORCE_SHARE,
                section_thickness: DEFAULT_SECTION_THICKNESS,
                tools: true,
            }));
        };
        let p = raw.get_ref();
        let key = |k: &str| format!("{KEY}.{k}");
        let at_cuts = match &p.at_cuts {
            Some(a) if *a.get_ref() && !has_stalks => {
                return Err(self.at(a.span(), key("at_cuts"), "pictures at cuts need [[stalk]] rows"))
            }
            Some(a) => *a.get_ref(),
            None => has_stalks,
        };
        let times: Vec<f64> =
            p.times.as_ref().map_or(Vec::new(), |t| t.get_ref().iter().map(|q| q.si).collect());
        if let Some(t) = &p.times {
            if let Some(w) = times.windows(2).find(|w| !(w[1] > w[0])) {
                return Err(self.at(
                    t.span(),
                    key("times"),
                    format!("times must increase ({} s is followed by {} s)", w[0], w[1]),
                ));
            }
        }
        let at_end = p.at_end.unwrap_or(has_stalks);
        if !at_cuts && !at_end && times.is_empty() {
            return Err(self.near(
                raw.span(),
                KEY,
                "no instant to draw: give times = [\"0.1 s\", …], at_end = true, or at_cuts = true (with [[stalk]] rows)",
            ));
        }
        let maps = match &p.maps {
            None => default_maps,
            Some(list) => self.names(
                list,
                &key("maps"),
                &[("stalk_speed", PictureMap::StalkSpeed), ("soil_force", PictureMap::SoilForce)],
            )?,
        };
        if let (Some(list), false) = (&p.maps, has_stalks) {
            if let Some(s) = list.get_ref().iter().find(|s| s.get_ref() == "stalk_speed") {
                return Err(self.at(s.span(), key("maps"), "stalk_speed pictures need [[stalk]] rows"));
            }
        }
        let views = match &p.views {
            None => vec![PictureView::Top, PictureView::Side],
            Some(list) => self.names(
                list,
                &key("views"),
                &[("top", PictureView::Top), ("side", PictureView::Side), ("front", PictureView::Front)],
            )?,
        };
        if let (Some(_), Some(w)) = (&p.pixel, &p.width) {
            return Err(self.at(w.span(), key("width"), "give either pixel or width, not both"));
        }
        let width = match &p.width {
            Some(w) if !(100..=8192).contains(w.get_ref()) => {
                return Err(self.at(w.span(), key("width"), "the plot width must lie in 100 to 8192 pixels"))
            }
            Some(w) => *w.get_ref(),
            None => DEFAULT_PICTURE_WIDTH,
        };
        Ok(Some(PicturesDef {
            at_cuts,
            at_end,
            times,
            maps,
            views,
            pixel: p.pixel.as_ref().map(|q| q.get_ref().si),
            width,
            high_force_share: p
                .high_force_share
                .as_ref()
                .map_or(DEFAULT_HIGH_FORCE_SHARE, |f| f.get_ref().value),
            section_thickness: p
                .section_thickness
                .as_ref()
                .map_or(DEFAULT_SECTION_THICKNESS, |q| q.get_ref().si),
            tools: p.tools.unwrap_or(true),
        }))
    }

    /// A non-empty list of distinct names, each one of `allowed`.
    fn names<T: Copy + PartialEq>(
        &self,
        list: &Spanned<Vec<Spanned<String>>>,
        key: &str,
        allowed: &[(&str, T)],
    ) -> R<Vec<T>> {
        if list.get_ref().is_empty() {
            return Err(self.at(list.span(), key, "the list is empty"));
        }
        let mut out = Vec::new();
        for s in list.get_ref() {
            let Some(&(_, v)) = allowed.iter().find(|(n, _)| *n == s.get_ref().as_str()) else {
                let names: Vec<String> = allowed.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                return Err(self.at(
                    s.span(),
                    key,
                    format!("unknown name: expected one of {}", names.join(", ")),
                ));
            };
            if out.contains(&v) {
                return Err(self.at(s.span(), key, "given twice"));
            }
            out.push(v);
        }
        Ok(out)
    }
}
