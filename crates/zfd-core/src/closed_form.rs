//! Closed-form 3-joint Lagrangian model (eq (4) of the paper): placeholder,
//! filled by the closed-form work.
