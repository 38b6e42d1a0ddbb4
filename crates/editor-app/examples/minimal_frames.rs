//! Baseline: frame interval of an almost empty eframe/wgpu window (one label), repainting
//! continuously, to separate the software rasterizer's per-frame floor from the editor's work.
//!
//! `cargo run --release -p softpca-editor --example minimal_frames -- [WIDTH]` (height = 0.625 ×
//! width). Knobs, as environment variables: `NOFILL=1` draws the panel without a fill (as the
//! editor does), `LABELS=N` adds N labels (`BUTTONS=1`: buttons instead), `NODITHER=1` turns
//! egui's dithering off, `PRESENT=fifo|mailbox|immediate|novsync` and `LATENCY=N` set the surface.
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
        let panel = if std::env::var("NOFILL").is_ok() {
            egui::CentralPanel::default().frame(egui::Frame::NONE)
        } else {
            egui::CentralPanel::default()
        };
        let labels: usize = std::env::var("LABELS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        let buttons = std::env::var_os("BUTTONS").is_some();
        panel.show(ui, |ui| {
            ui.label(format!("frame {}", self.iv.len()));
            for i in 0..labels {
                if buttons {
                    let _ = ui.button(format!("material number {i}"));
                } else {
                    ui.label(format!("material number {i}"));
                }
            }
        });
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
    let mut wgpu_options = egui_wgpu::WgpuConfiguration::default();
    match std::env::var("PRESENT").as_deref() {
        Ok("immediate") => wgpu_options.surface.present_mode = wgpu::PresentMode::Immediate,
        Ok("mailbox") => wgpu_options.surface.present_mode = wgpu::PresentMode::Mailbox,
        Ok("novsync") => wgpu_options.surface.present_mode = wgpu::PresentMode::AutoNoVsync,
        Ok("fifo") => wgpu_options.surface.present_mode = wgpu::PresentMode::Fifo,
        _ => {}
    }
    if let Ok(l) = std::env::var("LATENCY") {
        wgpu_options.surface.desired_maximum_frame_latency = l.parse().ok();
    }
    let opts = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([size, size * 0.625]),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options,
        dithering: std::env::var_os("NODITHER").is_none(),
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
