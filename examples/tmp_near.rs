use dicurve::synth::{render_side_view, SideViewParams};
fn main() {
    let p = SideViewParams {
        arc_length: 700.0,
        curvature: 1.0 / 125.0,
        root_angle_deg: Some(180.0),
        ..Default::default()
    };
    let img = render_side_view(&p).unwrap();
    let q = dicurve::image::quantise(&img, 8, false).unwrap();
    let bytes = dicurve::image::encode(&q, dicurve::image::OutputFormat::Png, None).unwrap();
    std::fs::write("/tmp/near.png", bytes).unwrap();
}
