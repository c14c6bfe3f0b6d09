// The scan's element type.
alias E = f32;
