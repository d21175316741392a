// Internal to anamorph::io: the PLY elements other than the splats' own (cameras, metadata), kept in
// SplatCloud::extra_elements byte-exactly: read from a binary or ASCII body (list properties
// included) and written back in any encoding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "anamorph/model/splat_cloud.h"
#include "ply_elements.h"

namespace anamorph::ply {

// Reads element e's binary rows at data + off (data holds `size` bytes); returns the offset after it.
size_t read_extra_element_binary(const Element& e, const uint8_t* data, size_t size, size_t off, bool swap,
                                 const ErrorPrefix& err, ExtraElement& out);
// Reads element e's ASCII rows from the cursor.
void read_extra_element_ascii(const Element& e, AsciiCursor& cur, const ErrorPrefix& err, ExtraElement& out);

// Throws InputError ("cannot write 'PATH': ...") when x's types or names are not PLY's or its bytes
// do not hold exactly x.count rows.
void check_extra_element(const std::filesystem::path& path, const ExtraElement& x);
// The element's header lines ("element NAME COUNT\n" and its "property ..." lines).
std::string extra_element_header(const ExtraElement& x);
// Appends its rows to out: binary (byte-swapped when `swap`) or ASCII (one line per row).
void append_extra_element_binary(std::string& out, const ExtraElement& x, bool swap);
void append_extra_element_ascii(std::string& out, const ExtraElement& x);

// Appends a value of type t (host order bytes at p) as ASCII PLY writes it (floats in their shortest
// round-trip form).
void append_ascii_value(std::string& out, const uint8_t* p, Type t);

}  // namespace anamorph::ply
