//! The editor's drawing: the histogram (of values, or the joint one of
//! value and gradient magnitude), the TF range, the opacity curve over its
//! colours, the points, the colour bar and its stops, and the axes.

use super::*;

impl TransferEditor {
    /// The histogram of values: bars over their own range.
    fn paint_bars(&self, painter: &egui::Painter, plot: Rect, geo: &EditorGeometry, histogram: &Histogram, dark_mode: bool) {
        let counts: Vec<f32> = if self.log_scale { histogram.log_counts() } else { histogram.bins.iter().map(|&c| c as f32).collect() };
        let top = counts.iter().copied().fold(0.0f32, f32::max);
        if top > 0.0 {
            let bar_color = if dark_mode { Color32::from_gray(95) } else { Color32::from_gray(185) };
            let [h0, h1] = histogram.range;
            let w = if h1 > h0 { (h1 - h0) / counts.len() as f32 } else { 0.0 };
            for (i, &c) in counts.iter().enumerate() {
                if c <= 0.0 {
                    continue;
                }
                let (x0, mut x1) = (geo.screen_x(h0 + i as f32 * w), geo.screen_x(h0 + (i + 1) as f32 * w));
                x1 = x1.max(x0 + 1.0);
                let y = plot.bottom() - c / top * (plot.height() - TAB_HEIGHT);
                painter.rect_filled(Rect::from_min_max(pos2(x0, y), pos2(x1, plot.bottom())), 0.0, bar_color);
            }
        }
    }

    /// The joint histogram over the values it counts, gradient magnitude up.
    fn paint_joint(
        &self,
        painter: &egui::Painter,
        plot: Rect,
        geo: &EditorGeometry,
        joint: &JointHistogram,
        texture: egui::TextureId,
        weak: Color32,
    ) {
        let [v0, v1] = joint.value_range;
        let area = Rect::from_min_max(pos2(geo.screen_x(v0), plot.top() + TAB_HEIGHT), pos2(geo.screen_x(v1), plot.bottom()));
        let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
        painter.image(texture, area, uv, Color32::WHITE);
        let label = format!("gradient 0 to {}/voxel", format_value(joint.gradient_top, joint.value_range));
        painter.text(pos2(plot.right() - 3.0, plot.top() + TAB_HEIGHT + 1.0), Align2::RIGHT_TOP, label, FontId::proportional(10.0), weak);
    }

    pub(super) fn paint(&self, ui: &egui::Ui, rect: Rect, geo: &EditorGeometry, t: &Transfer, histogram: &Histogram, hover: Option<Pos2>) {
        let painter = ui.painter_at(rect);
        let visuals = ui.visuals();
        let (plot, bar) = (geo.plot, geo.bar);
        let text_color = visuals.text_color();
        let weak = visuals.weak_text_color();
        let grid = visuals.widgets.noninteractive.bg_stroke.color;
        let accent = visuals.selection.stroke.color;
        let small = FontId::proportional(10.0);

        painter.rect_filled(plot, 0.0, visuals.extreme_bg_color);

        if let (true, Some((joint, Some(texture)))) = (self.joint_view, &self.joint) {
            self.paint_joint(&painter, plot, geo, joint, texture.0.id(), weak);
        } else {
            self.paint_bars(&painter, plot, geo, histogram, visuals.dark_mode);
        }

        // Grid: alpha 0.5 and the x ticks.
        let ticks = nice_ticks(geo.domain, (plot.width() / 55.0).floor().max(2.0) as usize);
        for &(v, _) in &ticks {
            let x = geo.screen_x(v);
            painter.line_segment([pos2(x, plot.top()), pos2(x, plot.bottom())], Stroke::new(0.5, grid));
        }
        painter.line_segment([pos2(plot.left(), geo.screen_y(0.5)), pos2(plot.right(), geo.screen_y(0.5))], Stroke::new(0.5, grid));

        // Outside the TF range: shaded.
        let (rlo, rhi) = (geo.screen_x(geo.range[0]), geo.screen_x(geo.range[1]));
        let shade = Color32::from_black_alpha(if visuals.dark_mode { 90 } else { 40 });
        painter.rect_filled(Rect::from_min_max(plot.left_top(), pos2(rlo.max(plot.left()), plot.bottom())), 0.0, shade);
        painter.rect_filled(Rect::from_min_max(pos2(rhi.min(plot.right()), plot.top()), plot.right_bottom()), 0.0, shade);

        // The area under the opacity curve in the TF's colours, then the curve.
        let mut xs: Vec<f32> = (0..=plot.width().ceil() as usize / 2).map(|k| plot.left() + 2.0 * k as f32).collect();
        xs.push(plot.right());
        xs.extend(t.opacity.iter().map(|p| geo.opacity_pos(*p).x));
        xs.retain(|x| (plot.left()..=plot.right()).contains(x));
        xs.sort_by(f32::total_cmp);
        xs.dedup();
        let column = |sx: f32| {
            let x = Transfer::position(geo.range, geo.value_at(sx));
            (t.alpha_at(x), t.rgb_at(x))
        };
        let mut fill = Mesh::default();
        for (k, &sx) in xs.iter().enumerate() {
            let (a, rgb) = column(sx);
            let [r, g, b] = display_rgb(rgb);
            let c = Color32::from_rgba_unmultiplied(r, g, b, 110);
            fill.colored_vertex(pos2(sx, geo.screen_y(a)), c);
            fill.colored_vertex(pos2(sx, plot.bottom()), c);
            if k > 0 {
                let i = 2 * k as u32;
                fill.add_triangle(i - 2, i - 1, i);
                fill.add_triangle(i - 1, i, i + 1);
            }
        }
        painter.add(Shape::mesh(fill));
        let mut curve = vec![pos2(plot.left(), geo.screen_y(t.opacity[0][1]))];
        curve.extend(t.opacity.iter().map(|p| geo.opacity_pos(*p)));
        curve.push(pos2(plot.right(), geo.screen_y(t.opacity[t.opacity.len() - 1][1])));
        painter.line(curve, Stroke::new(1.5, text_color));

        // Range handles: a line and a tab at the top.
        for (x, hi) in [(rlo, false), (rhi, true)] {
            let dragged = self.drag.is_some_and(|d| d.handle == if hi { Handle::RangeHi } else { Handle::RangeLo });
            let stroke = Stroke::new(if dragged { 2.0 } else { 1.0 }, accent);
            painter.line_segment([pos2(x, plot.top()), pos2(x, plot.bottom())], stroke);
            let (outer, y0, y1) = (if hi { x + 6.0 } else { x - 6.0 }, plot.top(), plot.top() + TAB_HEIGHT);
            painter.add(Shape::convex_polygon(
                vec![pos2(x, y0), pos2(outer, y0), pos2(outer, y1 - 3.0), pos2(x, y1)],
                accent,
                Stroke::NONE,
            ));
        }

        // Opacity points.
        for (i, p) in t.opacity.iter().enumerate() {
            let selected = self.selected == Some(Handle::Opacity(i));
            let [r, g, b] = display_rgb(t.rgb_at(p[0]));
            let (radius, stroke) =
                if selected { (POINT_RADIUS + 1.5, Stroke::new(2.0, accent)) } else { (POINT_RADIUS, Stroke::new(1.0, text_color)) };
            painter.circle(geo.opacity_pos(*p), radius, Color32::from_rgb(r, g, b), stroke);
        }
        painter.rect_stroke(plot, 0.0, Stroke::new(1.0, grid), StrokeKind::Outside);

        // Y axis.
        for (a, label) in [(0.0, "0"), (0.5, "0.5"), (1.0, "1")] {
            painter.text(pos2(plot.left() - 4.0, geo.screen_y(a)), Align2::RIGHT_CENTER, label, small.clone(), text_color);
        }
        painter.text(pos2(plot.left().max(rlo + 6.0) + 3.0, plot.top() + 1.0), Align2::LEFT_TOP, "opacity", small.clone(), weak);

        // The colour bar over the whole domain, and the stops' markers under it.
        let mut strip = Mesh::default();
        let n = (bar.width() / 2.0).ceil() as u32;
        for k in 0..=n {
            let sx = bar.left() + bar.width() * k as f32 / n as f32;
            let [r, g, b] = display_rgb(t.rgb_at(Transfer::position(geo.range, geo.value_at(sx))));
            let c = Color32::from_rgb(r, g, b);
            strip.colored_vertex(pos2(sx, bar.top()), c);
            strip.colored_vertex(pos2(sx, bar.bottom()), c);
            if k > 0 {
                let i = 2 * k;
                strip.add_triangle(i - 2, i - 1, i);
                strip.add_triangle(i - 1, i, i + 1);
            }
        }
        painter.add(Shape::mesh(strip));
        painter.rect_stroke(bar, 0.0, Stroke::new(1.0, grid), StrokeKind::Outside);
        painter.text(pos2(plot.left() - 4.0, bar.center().y), Align2::RIGHT_CENTER, "rgb", small.clone(), weak);
        for (i, c) in t.color.iter().enumerate() {
            let selected = self.selected == Some(Handle::Color(i));
            let x = geo.stop_pos(c[0]).x;
            let [r, g, b] = display_rgb(Vec3::new(c[1], c[2], c[3]));
            let (half, stroke) = if selected { (5.0, Stroke::new(2.0, accent)) } else { (4.0, Stroke::new(1.0, text_color)) };
            let (y0, y1) = (bar.bottom() + 3.0, bar.bottom() + 3.0 + MARKER_HEIGHT);
            painter.add(Shape::convex_polygon(
                vec![pos2(x, y0 - 4.0), pos2(x + half, y0), pos2(x + half, y1), pos2(x - half, y1), pos2(x - half, y0)],
                Color32::from_rgb(r, g, b),
                stroke,
            ));
        }

        // X axis labels in data units, kept inside the widget.
        let y = bar.bottom() + MARKER_HEIGHT + 4.0;
        for (v, label) in ticks {
            let galley = painter.layout_no_wrap(label, small.clone(), text_color);
            let w = galley.size().x;
            let x = (geo.screen_x(v) - 0.5 * w).clamp(rect.left(), rect.right() - w);
            painter.galley(pos2(x, y), galley, weak);
        }

        // What is under the pointer.
        if let Some(p) = hover
            && plot.contains(p)
        {
            let v = geo.value_at(p.x);
            let text = format!("{}  α {:.2}", format_value(v, geo.domain), t.alpha_at(Transfer::position(geo.range, v)));
            painter.text(pos2(plot.right() - 3.0, plot.top() + 1.0), Align2::RIGHT_TOP, text, small, text_color);
        }
    }
}
