// oiio_dump FILE: prints every subimage and MIP level of FILE as OpenImageIO
// reads it (ImageInput, converted to float), so the baker tests can compare
// the values another implementation sees with what they baked.  Output:
//   level SUBIMAGE MIPLEVEL WIDTH HEIGHT CHANNELS NAME...
//   one line per texel (rows top first): CHANNELS values, %.9g
// Exit 1 when the file cannot be read.
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <vector>

using namespace OIIO;

int main(int argc, char **argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: oiio_dump FILE\n");
        return 2;
    }
    auto in = ImageInput::open(argv[1]);
    if (!in) {
        std::fprintf(stderr, "oiio_dump: %s\n", geterror().c_str());
        return 1;
    }
    for (int s = 0; in->seek_subimage(s, 0); s++) {
        for (int m = 0; in->seek_subimage(s, m); m++) {
            const ImageSpec &spec = in->spec();
            std::printf("level %d %d %d %d %d", s, m, spec.width, spec.height, spec.nchannels);
            for (const auto &name : spec.channelnames)
                std::printf(" %s", name.c_str());
            std::printf("\n");
            std::vector<float> px((size_t)spec.width * spec.height * spec.nchannels);
            if (!in->read_image(s, m, 0, spec.nchannels, TypeDesc::FLOAT, px.data())) {
                std::fprintf(stderr, "oiio_dump: %s\n", in->geterror().c_str());
                return 1;
            }
            for (size_t t = 0; t < (size_t)spec.width * spec.height; t++) {
                for (int c = 0; c < spec.nchannels; c++)
                    std::printf(c ? " %.9g" : "%.9g", px[t * spec.nchannels + c]);
                std::printf("\n");
            }
        }
    }
    return 0;
}
