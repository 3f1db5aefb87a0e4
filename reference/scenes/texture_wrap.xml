<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'texture_wrap': Texture wrap modes and filters: the wood bitmap at uv scale 2 on six tiles — repeat, clamp and mirror (left to right), bilinear above and nearest below — so that u' and v' run past 1; kd is the bitmap's luminance (Mitsuba's weights). -->
    <integrator type="classic">
        <rgb name="Ia" value="0.3, 0.3, 0.3" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0123" y="0.0071" z="5.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <string name="bump_cells" value="object_3=64:64:2.0:2.0:1:0,object_4=64:64:2.0:2.0:1:0,object_5=64:64:2.0:2.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="55.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0123, 0.0071, 5.0" target="0.0123, 0.0071, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="96" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_repeat_bilinear">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_clamp_bilinear">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="clamp" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_mirror_bilinear">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="mirror" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_repeat_nearest">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="nearest" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_clamp_nearest">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="nearest" />
            <string name="wrap_mode" value="clamp" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_mirror_nearest">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="1.0" />
        <texture type="bitmap" name="kd">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="bilinear" />
            <string name="wrap_mode" value="repeat" />
            <transform name="to_uv">
                <scale x="1.0" y="1.0" />
            </transform>
        </texture>
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="bitmap" name="Od">
            <string name="filename" value="texture_wrap.texture0.png" />
            <string name="filter_type" value="nearest" />
            <string name="wrap_mode" value="mirror" />
            <transform name="to_uv">
                <scale x="2.0" y="2.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-1.0" y="2.0" z="4.0" />
        <rgb name="intensity" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="rectangle" id="object_0">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="-1.6" y="0.8" z="0.0" />
        </transform>
        <ref id="mat_repeat_bilinear" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_1">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="0.0" y="0.8" z="0.0" />
        </transform>
        <ref id="mat_clamp_bilinear" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_2">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="1.6" y="0.8" z="0.0" />
        </transform>
        <ref id="mat_mirror_bilinear" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_3">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="-1.6" y="-0.8" z="0.0" />
        </transform>
        <ref id="mat_repeat_nearest" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_4">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="0.0" y="-0.8" z="0.0" />
        </transform>
        <ref id="mat_clamp_nearest" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_5">
        <transform name="to_world">
            <scale x="0.72" y="0.72" z="0.72" />
            <translate x="1.6" y="-0.8" z="0.0" />
        </transform>
        <ref id="mat_mirror_nearest" name="bsdf" />
    </shape>
</scene>
