<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'whitted_tinyraytracer': ssloy's tinyraytracer scene re-created from its parameters: ivory, glass, red-rubber and mirror spheres over a checkerboard (y = −4, |x| < 10, −30 < z < −10, tiles of 2), three point lights without falloff (intensities 1.5, 1.8, 1.7, of its early versions), the background also past depth 4. Its albedo (diffuse, specular, reflect, refract) is kd, ks, kr, kt; its 1.05 rad vertical field of view is 75.36° horizontal at 4:3. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.0, 0.0, 0.0" />
        <rgb name="background" value="0.2, 0.7, 0.8" />
        <boolean name="shadows" value="true" />
        <point name="eye" x="0.0123" y="0.0071" z="0.0" />
        <boolean name="whitted" value="true" />
        <integer name="max_depth" value="4" />
        <float name="min_weight" value="0.0" />
        <vector name="fatt_light_0" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_0" value="false" />
        <vector name="fatt_light_1" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_1" value="false" />
        <vector name="fatt_light_2" x="1.0" y="0.0" z="0.0" />
        <boolean name="fatt_clamp_light_2" value="false" />
        <string name="bump_cells" value="object_4=2:2:5.0:5.0:1:0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="75.35734736443491" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0123, 0.0071, 0.0" target="0.0123, 0.0071, -1.0" up="0.0, 1.0, 0.0" />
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
    <bsdf type="classic_phong" id="mat_ivory">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.9" />
        <float name="ks" value="0.5" />
        <float name="n" value="50.0" />
        <rgb name="Od" value="0.4, 0.4, 0.3" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.1, 0.1, 0.1" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_glass">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.0" />
        <float name="ks" value="0.9" />
        <float name="n" value="125.0" />
        <rgb name="Od" value="0.6, 0.7, 0.8" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.1, 0.1, 0.1" />
        <rgb name="kt" value="0.8, 0.8, 0.8" />
        <float name="ior" value="1.5" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_red_rubber">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="1.4" />
        <float name="ks" value="0.3" />
        <float name="n" value="10.0" />
        <rgb name="Od" value="0.3, 0.1, 0.1" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_mirror">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="0.0" />
        <float name="ks" value="16.0" />
        <float name="n" value="1425.0" />
        <rgb name="Od" value="1.0, 1.0, 1.0" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.8, 0.8, 0.8" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <bsdf type="classic_phong" id="mat_checker">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.0" />
        <float name="kd" value="1.0" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <texture type="checkerboard" name="Od">
            <texture type="srgb" name="color0">
                <rgb name="color" value="0.3, 0.3, 0.3" />
                <boolean name="unbounded" value="true" />
            </texture>
            <texture type="srgb" name="color1">
                <rgb name="color" value="0.3, 0.21, 0.09" />
                <boolean name="unbounded" value="true" />
            </texture>
            <transform name="to_uv">
                <scale x="5.0" y="5.0" />
            </transform>
        </texture>
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
        <rgb name="kr" value="0.0, 0.0, 0.0" />
        <rgb name="kt" value="0.0, 0.0, 0.0" />
        <float name="ior" value="1.0" />
        <boolean name="fresnel" value="false" />
    </bsdf>
    <emitter type="point" id="light_0">
        <point name="position" x="-20.0" y="20.0" z="20.0" />
        <rgb name="intensity" value="1.5, 1.5, 1.5" />
    </emitter>
    <emitter type="point" id="light_1">
        <point name="position" x="30.0" y="50.0" z="-25.0" />
        <rgb name="intensity" value="1.8, 1.8, 1.8" />
    </emitter>
    <emitter type="point" id="light_2">
        <point name="position" x="30.0" y="20.0" z="30.0" />
        <rgb name="intensity" value="1.7, 1.7, 1.7" />
    </emitter>
    <shape type="sphere" id="object_0">
        <point name="center" x="-3.0" y="0.0" z="-16.0" />
        <float name="radius" value="2.0" />
        <ref id="mat_ivory" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_1">
        <point name="center" x="-1.0" y="-1.5" z="-12.0" />
        <float name="radius" value="2.0" />
        <ref id="mat_glass" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_2">
        <point name="center" x="1.5" y="-0.5" z="-18.0" />
        <float name="radius" value="3.0" />
        <ref id="mat_red_rubber" name="bsdf" />
    </shape>
    <shape type="sphere" id="object_3">
        <point name="center" x="7.0" y="5.0" z="-18.0" />
        <float name="radius" value="4.0" />
        <ref id="mat_mirror" name="bsdf" />
    </shape>
    <shape type="rectangle" id="object_4">
        <transform name="to_world">
            <scale x="10.0" y="10.0" z="1.0" />
            <rotate x="1.0" y="0.0" z="0.0" angle="-90.0" />
            <translate x="0.0" y="-4.0" z="-20.0" />
        </transform>
        <ref id="mat_checker" name="bsdf" />
    </shape>
</scene>
