//! Every Python object that the pyo3 layer calls back into, in one list. Each is looked up
//! once per interpreter and cached (`GILOnceCell::import`); no other file in `rust/py/`
//! imports a module or reads a module attribute. The Python objects a user hands in (tasks,
//! laws, references) are not looked up at all: they describe themselves through
//! `native_spec()` (see `native.rs`).
use pyo3::prelude::*;
use pyo3::sync::GILOnceCell;

/// One cached `module.attr` lookup.
macro_rules! python_object {
    ($(#[$doc:meta])* $name:ident = $module:literal . $attr:literal) => {
        $(#[$doc])*
        pub(crate) fn $name(py: Python<'_>) -> PyResult<&Bound<'_, PyAny>> {
            static CELL: GILOnceCell<Py<PyAny>> = GILOnceCell::new();
            CELL.import(py, $module, $attr)
        }
    };
}

python_object!(
    /// Converts array-like arguments that are not already contiguous float64 arrays.
    numpy_ascontiguousarray = "numpy"."ascontiguousarray"
);
python_object!(
    /// What `TaskPriorityController.compute` returns: `CoreControlOutput._from_core`.
    core_control_output = "uvms_osc.control.output"."_core_output"
);
python_object!(
    /// One task's time series in `Simulator.result()`.
    task_record = "uvms_osc.simulation"."TaskRecord"
);
python_object!(
    /// What `Simulator.result()` returns.
    simulation_result = "uvms_osc.simulation"."SimulationResult"
);
python_object!(
    /// The run metadata of a result, the same function `uvms_osc.simulate` uses.
    run_metadata = "uvms_osc._metadata"."run_metadata"
);
python_object!(
    /// `Model.from_urdf`: the URDF (+ hydrodynamics) to schema-dict converter.
    urdf_spec_from_urdf = "uvms_osc.urdf"."spec_from_urdf"
);
python_object!(
    /// `Model.to_urdf`: writes a schema dict as URDF plus hydrodynamics sidecar.
    urdf_write_urdf = "uvms_osc.urdf"."write_urdf"
);
python_object!(
    /// What `ThrusterAllocator.allocate` returns.
    allocation = "uvms_osc.actuators"."Allocation"
);
python_object!(
    /// The run options of a loop from `options=` and its older keyword arguments.
    run_options_resolve = "uvms_osc.options"."resolve"
);
