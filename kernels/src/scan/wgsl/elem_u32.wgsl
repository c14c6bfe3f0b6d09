// The scan's element type.
alias E = u32;
