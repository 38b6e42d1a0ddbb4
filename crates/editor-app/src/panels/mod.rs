//! The editor's panels. Each draws from read-only inputs and returns [`Action`]s; the app applies
//! them to the session, so panels stay independent of each other and of the GPU.

pub mod browser;
pub mod edit;
pub mod gauge;
pub mod help;
pub mod polar;
pub mod preview;
pub mod slices;
pub mod sliders;
pub mod status;
pub mod toolbar;

use crate::state::MaterialSource;
use softpca::Attribute;
use softpca::BasisKind;
use softpca_edit::polytope::Vec5;

/// Something the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Load a material.
    Load(MaterialSource),
    /// Move an attribute to a value (live while dragging).
    Edit {
        /// Which.
        attribute: Attribute,
        /// Target in [0, 1].
        target: f64,
    },
    /// A slider drag began (edits until [`Action::EndGesture`] form one undo step).
    BeginGesture,
    /// The slider drag ended.
    EndGesture,
    /// Reset an attribute to the loaded material's value (ctrl-click).
    Reset(Attribute),
    /// Back to the material as loaded, bit for bit (undo to the start; redo returns).
    ResetAll,
    /// Save the edited material as MERL to the save field's path (asks first when it exists).
    Save,
    /// Save to this path, replacing it if it exists (the answer to the overwrite prompt).
    SaveAs(std::path::PathBuf),
    /// Leave the existing file alone (the overwrite prompt's cancel).
    CancelSave,
    /// Render the edited sphere to the export field's path (`.exr` when true, else `.png`).
    Export {
        /// OpenEXR (linear) rather than PNG (sRGB).
        exr: bool,
    },
    /// Put the key light back where it starts.
    ResetLight,
    /// Show or hide the help overlay.
    ToggleHelp,
    /// Switch between the side-by-side and the split view.
    ToggleSplit,
    /// Dismiss the newest message.
    DismissMessage,
    /// Light with an OpenEXR lat-long environment from this file.
    LoadEnvironment(std::path::PathBuf),
    /// Undo one step.
    Undo,
    /// Redo one step.
    Redo,
    /// Jump to a point picked in a slice view.
    JumpTo {
        /// The space.
        basis: BasisKind,
        /// The point.
        point: Vec5,
    },
}
