//! Baseline: frame interval of an almost empty eframe/wgpu window (one label), repainting
//! continuously, to separate the software rasterizer's per-frame floor from the editor's work.
use std::time::Instant;

struct App {
    last: Option<Instant>,
    iv: Vec<f64>,
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let now = Instant::now();
        if let Some(l) = self.last {
            self.iv.push(now.duration_since(l).as_secs_f64() * 1e3);
        }
        self.last = Some(now);
        egui::CentralPanel::default().show(ui, |ui| ui.label(format!("frame {}", self.iv.len())));
        if self.iv.len() >= 60 {
            self.iv.sort_by(f64::total_cmp);
            println!("median frame interval {:.1} ms", self.iv[30]);
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
        ui.ctx().request_repaint();
    }
}

fn main() -> eframe::Result {
    let size = std::env::args()
        .nth(1)
        .and_then(|s| s.parse::<f32>().ok())
        .unwrap_or(640.0);
    let opts = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([size, size * 0.625]),
        renderer: eframe::Renderer::Wgpu,
        persist_window: false,
        ..Default::default()
    };
    eframe::run_native(
        "minimal",
        opts,
        Box::new(|_| {
            Ok(Box::new(App {
                last: None,
                iv: Vec::new(),
            }))
        }),
    )
}
