//! Pictures of scenes and roadmaps (SVG).
