//! The pyo3 layer only: argument checking, NumPy conversion, error mapping. No algorithm
//! lives here.
use pyo3::prelude::*;

mod actuators;
mod control;
pub(crate) mod convert;
mod current;
mod law_kernels;
mod loop_eval;
mod model;
mod native;
mod py_modules;
mod sim;

pyo3::create_exception!(
    uvms_osc._core,
    ModelError,
    pyo3::exceptions::PyValueError,
    "A model description that cannot be built; the message names the field path."
);

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<control::PyController>()?;
    m.add_class::<control::PyControlFactors>()?;
    m.add_class::<actuators::PyAllocator>()?;
    m.add_class::<sim::PySimulator>()?;
    m.add_class::<loop_eval::PyLoopEvaluator>()?;
    m.add_class::<law_kernels::PyGSTAKernel>()?;
    m.add_class::<law_kernels::PyPDKernel>()?;
    m.add_function(pyo3::wrap_pyfunction!(sim::run_batch, m)?)?;
    m.add("DEFAULT_RANK_THRESHOLD", crate::control::DEFAULT_RANK_THRESHOLD)?;
    m.add("DEFAULT_TRANSITION_WIDTH", crate::control::DEFAULT_TRANSITION_WIDTH)?;
    m.add("SATURATION_TOL", crate::sim::simulator::SATURATION_TOL)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
