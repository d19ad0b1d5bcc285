//! (module under construction; see the open issues)
