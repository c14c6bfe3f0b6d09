// The scan's element type.
alias E = i32;
