//! GPU primitives with CPU twins (land with the primitives issue).
